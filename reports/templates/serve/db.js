// sawbench serve: what the device keeps of a campaign, shared by the pages and the service worker.
//
// One IndexedDB database per campaign ("sawbench:<campaign id>"):
//   queue    entries waiting to be sent, in the order they were made (key: submission id)
//   refused  entries the server refused, kept with its answer until re-applied or discarded
//   sent     what this device recorded (trial, version, controller), newest last
//   meta     the campaign's states as last fetched, the plan of its trials, the offline version
// Sending is done by one sender at a time for all tabs (a lease in "meta", taken in one
// transaction), oldest entry first, so several tabs never race each other.
// The run queue (which trial is next) mirrors sawbench/serve/navigation.py and the stop rule of
// sawbench/campaign/stoprules.py, so the device can choose the next trial with no connection.
(function (root) {
  "use strict";
  var STORES = ["queue", "refused", "sent", "meta"];
  var LEASE_MS = 30000;
  var SENT_KEPT = 500;
  // a POST with no answer by then is given up and sent again later (the server answers a repeated
  // submission id as the first time): a connection that died without a word must not hold the sender
  var SEND_WAIT_MS = 20000;  // under LEASE_MS: the sender keeps its lease while it waits

  function promise(req) {
    return new Promise(function (resolve, reject) {
      req.onsuccess = function () { resolve(req.result); };
      req.onerror = function () { reject(req.error); };
    });
  }

  function open(campaign) {
    return new Promise(function (resolve, reject) {
      var req = root.indexedDB.open("sawbench:" + campaign, 1);
      req.onupgradeneeded = function () {
        var db = req.result;
        STORES.forEach(function (name) {
          if (!db.objectStoreNames.contains(name)) {
            db.createObjectStore(name, { keyPath: name === "meta" ? "key" : "id" });
          }
        });
      };
      req.onsuccess = function () { resolve(new Db(req.result)); };
      req.onerror = function () { reject(req.error); };
      req.onblocked = function () { reject(new Error("database blocked")); };
    });
  }

  function Db(idb) { this.idb = idb; }
  // run fn(store, tx) in one transaction; resolves with what fn's last request gave once it commits
  Db.prototype.tx = function (name, mode, fn) {
    var idb = this.idb;
    return new Promise(function (resolve, reject) {
      var t = idb.transaction(name, mode);
      var out;
      Promise.resolve(fn(t.objectStore(name), t)).then(function (v) { out = v; });
      t.oncomplete = function () { resolve(out); };
      t.onerror = function () { reject(t.error); };
      t.onabort = function () { reject(t.error || new Error("transaction aborted")); };
    });
  };
  Db.prototype.all = function (name) {
    return this.tx(name, "readonly", function (s) { return promise(s.getAll()); });
  };
  Db.prototype.get = function (name, key) {
    return this.tx(name, "readonly", function (s) { return promise(s.get(key)); });
  };
  Db.prototype.put = function (name, value) {
    return this.tx(name, "readwrite", function (s) { return promise(s.put(value)); });
  };
  Db.prototype.del = function (name, key) {
    return this.tx(name, "readwrite", function (s) { return promise(s["delete"](key)); });
  };
  Db.prototype.meta = function (key) {
    return this.get("meta", key).then(function (r) { return r ? r.value : null; });
  };
  Db.prototype.setMeta = function (key, value) { return this.put("meta", { key: key, value: value }); };
  Db.prototype.queue = function () {
    return this.all("queue").then(function (q) { return q.sort(function (a, b) { return a.queued - b.queued || (a.seq || 0) - (b.seq || 0); }); });
  };
  Db.prototype.remember = function (sent) {  // what this device recorded, newest last
    var db = this;
    return db.put("sent", sent).then(function () { return db.all("sent"); }).then(function (all) {
      all.sort(function (a, b) { return a.when - b.when; });
      var old = all.slice(0, Math.max(0, all.length - SENT_KEPT));
      return Promise.all(old.map(function (s) { return db.del("sent", s.id); }));
    });
  };
  // take the sending lease for owner (true when it is ours now); one readwrite transaction, so atomic
  Db.prototype.lease = function (owner) {
    return this.tx("meta", "readwrite", function (s) {
      return promise(s.get("lease")).then(function (r) {
        var now = Date.now();
        if (r && r.value.owner !== owner && r.value.until > now) { return false; }
        s.put({ key: "lease", value: { owner: owner, until: now + LEASE_MS } });
        return true;
      });
    });
  };
  Db.prototype.release = function (owner) {
    return this.tx("meta", "readwrite", function (s) {
      return promise(s.get("lease")).then(function (r) {
        if (r && r.value.owner === owner) { s["delete"]("lease"); }
      });
    });
  };

  // ------------------------------------------------------------------ sending
  // One entry to the server: "stored" (with the confirmation), "refused" (with the answer), or "retry".
  function send(entry) {
    var body = new FormData();
    entry.fields.forEach(function (kv) { body.append(kv[0], kv[1]); });
    if (entry.file) { body.append("log", entry.file, entry.fileName || "log"); }
    var abort = root.AbortController ? new root.AbortController() : null;
    var timer = abort ? setTimeout(function () { abort.abort(); }, SEND_WAIT_MS) : null;
    return fetch(entry.url, { method: "POST", body: body, credentials: "same-origin", cache: "no-store",
                              headers: { Accept: "application/json" }, redirect: "manual", signal: abort ? abort.signal : undefined })
      .then(function (r) {
        clearTimeout(timer);  // answered: the (small) answer is read in full
        if (r.status === 401 || r.status >= 500 || r.type === "opaqueredirect") { return { kind: "retry", status: r.status }; }
        return r.json().then(function (doc) {
          return { kind: doc.result === "stored" ? "stored" : "refused", status: r.status, answer: doc };
        }, function () { return { kind: "refused", status: r.status, answer: { title: "Refused", problems: ["answer " + r.status] } }; });
      }, function () { clearTimeout(timer); return { kind: "retry", status: 0 }; });
  }

  // Send the queue, oldest first, as the one sender: stop at the first entry that cannot be sent yet.
  // notify(event, entry, result) is told of each stored or refused entry; resolves with the number left.
  function flush(db, owner, notify) {
    return db.queue().then(function (q) {  // nothing to send: no lease (a page closed while holding one stalls the queue)
      return q.length ? db.lease(owner) : null;
    }).then(function (ours) {
      if (ours === null) { return 0; }
      if (!ours) { return db.queue().then(function (q) { return q.length; }); }
      function next() {
        return db.queue().then(function (q) {
          if (!q.length) { return 0; }
          var entry = q[0];
          return db.lease(owner).then(function () { return send(entry); }).then(function (res) {
            if (res.kind === "retry") { flush.unreachable = res.status === 0; return q.length; }
            flush.unreachable = false;
            var done = res.kind === "stored" ?
              db.remember({ id: entry.id, trial: entry.trial, controller: entry.controller, version: res.answer.version,
                            when: Date.now() }).then(function () {
                              return entry.reapplied ? db.del("refused", entry.reapplied) : null; }) :
              db.put("refused", { id: entry.id, trial: entry.trial, controller: entry.controller, fields: entry.fields,
                                  fileName: entry.fileName || "", queued: entry.queued, refusedAt: Date.now(),
                                  status: res.status, answer: res.answer, tab: entry.tab || "" });
            return done.then(function () { return db.del("queue", entry.id); }).then(function () {
              notify(res.kind, entry, res);
              return next();
            });
          });
        });
      }
      return next().then(function (left) { return db.release(owner).then(function () { return left; }); },
                         function (e) { return db.release(owner).then(function () { throw e; }); });
    });
  }

  // ------------------------------------------------------------------ which trial is next
  // states: id -> [version, status, fell, ruleMade]; queued entries become provisional states on top.
  function provisional(states, queue) {
    var out = {};
    Object.keys(states || {}).forEach(function (k) { out[k] = states[k]; });
    (queue || []).forEach(function (e) {
      var f = {};
      e.fields.forEach(function (kv) { f[kv[0]] = kv[1]; });
      var was = out[e.trial];
      var status = (f.status || "done").toLowerCase();
      var fell = f.fell === undefined || f.fell === "" ? null : /^(yes|y|true|1)$/i.test(f.fell);
      out[e.trial] = [(was ? was[0] : 0) + 1, status, fell, false, true];
    });
    return out;
  }

  function skips(trials, fell, held) {  // sawbench.campaign.stoprules.trials_to_skip
    var push = trials.filter(function (t) { return t.test === "push"; });
    var failed = {};
    push.forEach(function (t) {
      var key = t.controller + "|" + t.condition;
      if (!t.search && fell[t.id] === true && !failed[key]) { failed[key] = t; }
    });
    var skip = {};
    push.forEach(function (t) {
      if (held[t.id] || Object.prototype.hasOwnProperty.call(fell, t.id) || t.rule === "none" || t.rule === "search") { return; }
      var hit = failed[t.controller + "|" + t.condition];
      if (hit && t.order > hit.order) { skip[t.id] = hit.id; return; }
      if (t.rule === "escalation") {
        Object.keys(failed).forEach(function (k) {
          var f = failed[k];
          if (!skip[t.id] && f.controller === t.controller && f.direction === t.direction &&
              f.duration_ms === t.duration_ms && t.impulse > f.impulse && t.order > f.order) { skip[t.id] = f.id; }
        });
      }
    });
    return skip;
  }

  // Every trial's status as the device sees it: {id: {status, version, skippedBy, queued}}.
  function effective(plan, states) {
    var fell = {}, held = {};
    Object.keys(states).forEach(function (id) {
      var s = states[id];
      if (s[1] === "done" && s[2] !== null && s[2] !== undefined) { fell[id] = s[2] === true; }
      if (s[1] !== "pending" && !(s[1] === "not_run" && s[3])) { held[id] = true; }
    });
    var byId = {};
    plan.trials.forEach(function (t) { byId[t.id] = t; });
    Object.keys(fell).forEach(function (id) { if (!byId[id] || byId[id].test !== "push") { delete fell[id]; } });
    var skip = skips(plan.trials, fell, held);
    var out = {};
    plan.trials.forEach(function (t) {
      var s = states[t.id];
      if (held[t.id]) { out[t.id] = { status: s[1], version: s[0], queued: !!s[4] }; }
      else if (skip[t.id]) { out[t.id] = { status: "not_run", version: s ? s[0] : 0, skippedBy: skip[t.id] }; }
      else { out[t.id] = { status: "pending", version: s ? s[0] : 0 }; }
    });
    return { status: out, fell: fell, held: held };
  }

  // The trials still to run in scope, in run order (sawbench.serve.navigation.run_queue).
  function runQueue(plan, states, scope) {
    var eff = effective(plan, states);
    var last = {};
    plan.trials.forEach(function (t) {
      var key = t.protocol + "|" + t.controller + "|" + t.condition;
      last[key] = Math.max(last[key] || 0, t.order);
    });
    var stopped = {};
    plan.trials.forEach(function (t) {
      if (t.test === "push" && t.rule !== "none" && eff.fell[t.id] === true) { stopped[t.controller + "|" + t.condition] = true; }
    });
    var aborted = plan.trials.filter(function (t) { return eff.status[t.id].status === "aborted" && t.rerun; });
    var heldButAborted = {};
    Object.keys(eff.held).forEach(function (id) { heldButAborted[id] = true; });
    aborted.forEach(function (t) { delete heldButAborted[t.id]; });
    var skipAborted = aborted.length ? skips(plan.trials, eff.fell, heldButAborted) : {};
    var keyed = [];
    plan.trials.forEach(function (t) {
      if (eff.status[t.id].status === "pending") { keyed.push([[t.order, 0, t.order], t]); }
    });
    aborted.forEach(function (t) {
      if (!stopped[t.controller + "|" + t.condition] && !skipAborted[t.id]) {
        keyed.push([[last[t.protocol + "|" + t.controller + "|" + t.condition], 1, t.order], t]);
      }
    });
    keyed.sort(function (a, b) { return a[0][0] - b[0][0] || a[0][1] - b[0][1] || a[0][2] - b[0][2]; });
    return keyed.map(function (k) { return k[1]; }).filter(function (t) {
      return (!scope || !scope.test || t.test === scope.test) && (!scope || !scope.controller || t.controller === scope.controller);
    });
  }

  function newId() {
    var bytes = new Uint8Array(16);
    root.crypto.getRandomValues(bytes);
    return Array.prototype.map.call(bytes, function (b) { return ("0" + b.toString(16)).slice(-2); }).join("");
  }

  root.SawbenchDB = { open: open, send: send, flush: flush, provisional: provisional, effective: effective,
                      runQueue: runQueue, skips: skips, newId: newId };
})(typeof self !== "undefined" ? self : this);
