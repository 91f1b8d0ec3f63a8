// sawbench serve: what a flaky lab network needs; every page also works without this script.
//
// - The service worker (sw.js) keeps every page of the campaign on the device, so Next, Back,
//   Reload, the overview and the trial list work with no connection (where the browser allows
//   one: http://127.0.0.1, http://localhost or HTTPS).
// - Record puts the entry in the device's queue (IndexedDB, db.js); one sender (the worker, or
//   this page where there is none) sends the queue oldest first. With no connection the page goes
//   on to the next trial, chosen on the device; the header counts what waits to be sent.
// - An entry the server refuses is kept with its values ("your unsent entry" on its trial's
//   page, "Not sent" on the overview) until it is re-applied or discarded.
// - A draft of the open form is kept per trial (localStorage) and restored after a reload.
// - The controller-change warning compares with the last trial entered on this device.
// This file holds what every page does; entry.js (loaded after it) a trial's page, through
// window.SawbenchPage.
/* global SawbenchDB */
(function () {
  "use strict";
  var body = document.body;
  var campaign = body.dataset.campaign || "";
  var tab = SawbenchDB.newId();
  var DRAFT_PREFIX = "sawbench:draft:";
  var POLL_MS = 4000;
  var SKIP_IN_VIEW = { csrf: 1, version: 1, submission_id: 1, reason: 1, allow_suspicious: 1 };

  var net = document.getElementById("net-state");
  var queueNote = document.getElementById("queue-note");
  var saving = document.getElementById("offline-state");
  var reachable = navigator.onLine && !body.dataset.fromCache;  // a page from the device's copy: the server did not answer
  var dbp = window.indexedDB && campaign ? SawbenchDB.open(campaign).catch(function () { return null; }) : Promise.resolve(null);
  var worker = "serviceWorker" in navigator && window.isSecureContext ? navigator.serviceWorker : null;

  function el(tag, attrs, text) {
    var e = document.createElement(tag);
    Object.keys(attrs || {}).forEach(function (k) { e.setAttribute(k, attrs[k]); });
    if (text !== undefined) { e.textContent = text; }
    return e;
  }
  function say(e, text) { if (e) { e.textContent = text; e.hidden = !text; } }
  function clock(ms) { return new Date(ms).toLocaleTimeString([], { hour: "2-digit", minute: "2-digit" }); }
  function trialUrl(id) { return "/trial/" + encodeURIComponent(id); }

  // ------------------------------------------------------------------ the worker, or this page as the sender
  function post(to, type, opts) {
    return new Promise(function (resolve) {
      var ch = new MessageChannel();
      ch.port1.onmessage = function (ev) { resolve(ev.data || {}); };
      var m = { type: type, campaign: campaign };
      Object.keys(opts || {}).forEach(function (k) { m[k] = opts[k]; });
      to.postMessage(m, [ch.port2]);
    });
  }
  function ask(type, opts) {  // opts.wait: a flush request waits for a flush under way (see sw.js)
    if (worker && worker.controller) { return post(worker.controller, type, opts); }
    if (!worker) { return asSender(type); }
    // not controlled yet (the first visit): the active worker is still the one sender, so that a page
    // that goes away while sending never leaves the queue waiting on a sender that is gone
    return worker.getRegistration().then(function (reg) {
      return reg && reg.active ? post(reg.active, type, opts) : asSender(type);
    }, function () { return asSender(type); });
  }
  function asSender(type) {
    if (type !== "flush") { return Promise.resolve({}); }
    return dbp.then(function (db) {  // no worker (a plain-HTTP address on the LAN): this page sends
      return db ? SawbenchDB.flush(db, "tab-" + tab, function (kind, entry, res) {
        heard({ type: kind, campaign: campaign, id: entry.id, trial: entry.trial, tab: entry.tab, answer: res.answer, status: res.status });
      }).then(function (left) { reachable = !(left && SawbenchDB.flush.unreachable); return { waiting: left }; },
              function () { return {}; }) : {};
    });
  }

  function wantSync() {
    if (worker && worker.ready) {
      worker.ready.then(function (reg) { if (reg.sync) { return reg.sync.register("sawbench-send:" + campaign); } })
        .catch(function () { /* no Background Sync: the pages ask instead */ });
    }
  }

  function heard(m) {
    if (!m || m.campaign !== campaign) { return; }
    if (m.type === "saving" && saving) { say(saving, "Keeping the campaign on this device for offline use: " + m.done + " of " + m.of + " trials"); }
    if (m.type === "saved" && saving) { say(saving, ""); body.dataset.offlineReady = "1"; }
    if (m.type === "save-failed" && saving) { say(saving, "Could not keep the campaign on this device yet (" + m.error + "); trying again later."); }
    if (m.type === "queue") { reachable = !m.offline; }
    if (m.type === "stored" || m.type === "refused") {
      reachable = true;
      if (m.type === "stored") { dropDraft(m.trial); }
      if (m.tab !== tab && queueNote) {
        say(queueNote, m.type === "stored" ? "Sent the entry for " + m.trial + " that was waiting." :
          "The entry for " + m.trial + " that was waiting was not accepted: " + answerText(m.answer) +
          ". Its values are kept on its trial's page (your unsent entry).");
      }
    }
    refresh();
  }
  if (worker) {
    worker.addEventListener("message", function (ev) { heard(ev.data); });
    worker.startMessages();
  }

  function answerText(a) {
    a = a || {};
    return (a.title || "refused") + (a.problems && a.problems.length ? ": " + a.problems.join("; ") : "");
  }

  // ------------------------------------------------------------------ the header: online / offline / waiting
  function refresh() {
    return dbp.then(function (db) {
      return db ? Promise.all([db.queue(), db.all("refused")]) : [[], []];
    }).then(function (v) {
      var waiting = v[0].length, refused = v[1].length;
      var online = reachable && navigator.onLine;
      if (net) {
        net.hidden = false;
        net.className = "net " + (waiting ? "queued" : online ? "online" : "offline");
        net.textContent = online ? "online" : "offline";
        [[waiting, " waiting to send"], [refused, " not sent"]].forEach(function (part) {
          if (!part[0]) { return; }
          net.appendChild(document.createTextNode(" · " + part[0]));
          net.appendChild(el("span", { "class": "net-words" }, part[1]));  // on a phone the count alone
        });
        net.title = waiting || refused ? waiting + " entries waiting to send, " + refused + " not sent (see the overview)" : "";
        net.dataset.waiting = waiting;
        net.dataset.refused = refused;
      }
      showLists(v[0], v[1]);
      return v;
    });
  }

  // ------------------------------------------------------------------ drafts (per trial)
  function draftKey(trial) { return DRAFT_PREFIX + campaign + "|" + trial; }
  function dropDraft(trial) { try { window.localStorage.removeItem(draftKey(trial)); } catch (e) { /* none kept */ } }

  function labelOf(name) {
    var f = document.getElementById("field-" + name);
    var l = f && (f.querySelector("legend") || f.querySelector("label"));
    return l ? l.childNodes[0].textContent.trim() : name.replace(/_/g, " ");
  }

  function valuesList(entry) {
    var dl = el("dl", { "class": "record" });
    entry.fields.forEach(function (kv) {
      if (SKIP_IN_VIEW[kv[0]] || kv[1] === "") { return; }
      var d = el("div");
      d.appendChild(el("dt", {}, labelOf(kv[0])));
      d.appendChild(el("dd", {}, kv[1].replace(/_/g, " ")));
      dl.appendChild(d);
    });
    if (entry.fileName) { var d = el("div"); d.appendChild(el("dt", {}, "Motor log")); d.appendChild(el("dd", {}, entry.fileName)); dl.appendChild(d); }
    return dl;
  }

  // ------------------------------------------------------------------ after a save, on the next page
  function flashQueued(db) {
    var id = new URLSearchParams(window.location.search).get("queued");
    var box = document.getElementById("queued-flash");
    if (!id || !box || !db) { return Promise.resolve(); }
    return Promise.all([db.get("queue", id), db.get("sent", id)]).then(function (v) {
      var e = v[0];
      box.textContent = "";
      if (e) {
        box.appendChild(el("p", {}, "Saved on this device, waiting to send: "));
        box.firstChild.appendChild(el("b", {}, e.trial));
        box.appendChild(valuesList(e));
      } else if (v[1]) {
        box.appendChild(el("p", {}, "Recorded " + v[1].trial + " (version " + v[1].version + ")."));
      } else { return; }
      box.hidden = false;
    });
  }

  // ------------------------------------------------------------------ the overview: what waits, what was not sent
  function showLists(queue, refused) {
    var w = document.getElementById("waiting-list"), n = document.getElementById("not-sent");
    if (w) { list(w, "Waiting to send", queue, function (e) { return "entered " + clock(e.queued); }); }
    if (n) { list(n, "Not sent", refused, function (r) { return answerText(r.answer); }); }
  }

  function list(box, title, items, text) {
    box.textContent = "";
    box.hidden = !items.length;
    if (!items.length) { return; }
    box.appendChild(el("h2", {}, title + " (" + items.length + ")"));
    var ul = el("ul");
    items.forEach(function (x) {
      var li = el("li");
      li.appendChild(el("a", { href: trialUrl(x.trial) }, x.trial));
      li.appendChild(document.createTextNode(": " + text(x)));
      ul.appendChild(li);
    });
    box.appendChild(ul);
  }

  // ------------------------------------------------------------------ the trial list, filtered on the device
  function trialList(db) {
    var table = document.getElementById("trials");
    if (!table || !db || table.dataset.query === window.location.search.replace(/^\?/, "")) { return Promise.resolve(); }
    return Promise.all([db.meta("plan"), db.meta("states"), db.queue()]).then(function (v) {
      if (!v[0]) { return; }
      var q = new URLSearchParams(window.location.search);
      var st = SawbenchDB.effective(v[0], SawbenchDB.provisional(v[1] ? v[1].states : {}, v[2])).status;
      var needle = (q.get("q") || "").trim().toLowerCase();
      var rows = v[0].trials.filter(function (t) {
        return (!q.get("test") || t.test === q.get("test")) && (!q.get("controller") || t.controller === q.get("controller")) &&
          (!q.get("status") || st[t.id].status === q.get("status")) && (!needle || t.id.toLowerCase().indexOf(needle) >= 0);
      });
      var per = Number(table.dataset.perPage) || 50, pages = Math.max(1, Math.ceil(rows.length / per));
      var page = Math.min(Math.max(1, parseInt(q.get("page") || "1", 10) || 1), pages);
      var tbody = table.querySelector("tbody");
      tbody.textContent = "";
      rows.slice((page - 1) * per, page * per).forEach(function (t) {
        var tr = el("tr", { "class": "status-" + st[t.id].status });
        tr.appendChild(el("td", {}, String(t.order)));
        var td = el("td");
        td.appendChild(el("a", { href: trialUrl(t.id) }, t.id));
        tr.appendChild(td);
        tr.appendChild(el("td", {}, st[t.id].status.replace("_", " ") + (st[t.id].queued ? " (waiting to send)" : "")));
        tr.appendChild(el("td", { "class": "col-version" }, st[t.id].version ? String(st[t.id].version) : ""));
        tr.appendChild(el("td", { "class": "col-notes" }, ""));
        tbody.appendChild(tr);
      });
      ["test", "controller", "status", "q"].forEach(function (k) {
        var input = document.querySelector('#filters [name="' + k + '"]');
        if (input) { input.value = q.get(k) || ""; }
      });
      say(document.getElementById("matched"), rows.length + " trial(s)" + (pages > 1 ? ", page " + page + " of " + pages : "") + " (on this device).");
      var nav = document.getElementById("pages");
      if (nav) { nav.hidden = true; }
    });
  }

  // ------------------------------------------------------------------ what entry.js uses
  var hooks = [], polls = [];
  window.SawbenchPage = { el: el, say: say, clock: clock, valuesList: valuesList, answerText: answerText, ask: ask,
                          wantSync: wantSync, refresh: refresh, draftKey: draftKey, dropDraft: dropDraft, dbp: dbp,
                          tab: tab, hooks: hooks, polls: polls, reachable: function (v) { reachable = v; } };

  // ------------------------------------------------------------------ start
  if (worker) {
    worker.register("/sw.js?campaign=" + encodeURIComponent(campaign), { scope: "/" }).catch(function () { worker = null; });
    var controlled = function () { if (worker && worker.controller) { body.dataset.worker = "1"; } };
    worker.addEventListener("controllerchange", function () { controlled(); ask("sync-campaign"); });
    controlled();
    worker.ready.then(function (reg) {  // activated while this page loaded: ask it to take this page too
      if (!worker.controller && reg.active) { reg.active.postMessage({ type: "claim", campaign: campaign }); }
    });
  }
  window.addEventListener("online", function () { reachable = true; ask("flush").then(refresh); });
  window.addEventListener("offline", function () { reachable = false; refresh(); });
  var flash = document.getElementById("flash");
  if (flash && flash.dataset.trialId) { dropDraft(flash.dataset.trialId); }
  var started = function () { return dbp.then(function (db) {
    if (db && !body.dataset.fromCache) {  // the server's scope of Next, for the device to follow offline
      db.setMeta("scope", { test: body.dataset.scopeTest || "", controller: body.dataset.scopeController || "" });
    }
    var work = [flashQueued(db), trialList(db), refresh()].concat(hooks.map(function (h) { return h(db); }));
    return Promise.all(work).then(function () {
      body.dataset.ready = "1";
      return ask("flush");
    }).then(function () {
      refresh();
      if (worker && worker.controller) { ask("sync-campaign"); }
      window.setInterval(function () {
        dbp.then(function (d) { return d ? d.queue() : []; }).then(function (q) { if (q.length) { ask("flush").then(refresh); } });
        polls.forEach(function (p) { p(db); });
      }, POLL_MS);
    });
  }); };
  // after every deferred script (entry.js registers its hooks when it runs): the document is already
  // "interactive" while they run, and one still loading (entry.js from the worker's cache on a busy
  // device) would miss the start, leaving the form to the browser's own submit
  if (document.readyState === "complete") { started(); } else { document.addEventListener("DOMContentLoaded", started); }
})();
