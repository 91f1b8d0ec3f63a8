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
/* global SawbenchDB */
(function () {
  "use strict";
  var body = document.body;
  var campaign = body.dataset.campaign || "";
  var tab = SawbenchDB.newId();
  var DRAFT_PREFIX = "sawbench:draft:";
  var POLL_MS = 4000;
  var SKIP_IN_DRAFT = { csrf: 1, version: 1, submission_id: 1 };
  var SKIP_IN_VIEW = { csrf: 1, version: 1, submission_id: 1, reason: 1, allow_suspicious: 1 };

  var net = document.getElementById("net-state");
  var form = document.getElementById("outcome-form");
  var card = document.getElementById("trial");
  var sendState = document.getElementById("send-state");
  var queueNote = document.getElementById("queue-note");
  var saving = document.getElementById("offline-state");
  var reachable = navigator.onLine;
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
  function fieldsOf(entry) { var f = {}; entry.fields.forEach(function (kv) { f[kv[0]] = kv[1]; }); return f; }
  function trialUrl(id) { return "/trial/" + encodeURIComponent(id); }

  // ------------------------------------------------------------------ the worker, or this page as the sender
  function ask(type) {
    if (worker && worker.controller) {
      return new Promise(function (resolve) {
        var ch = new MessageChannel();
        ch.port1.onmessage = function (ev) { resolve(ev.data || {}); };
        worker.controller.postMessage({ type: type, campaign: campaign }, [ch.port2]);
      });
    }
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

  function formFields(all) {
    var out = [];
    Array.prototype.forEach.call(form.elements, function (e) {
      if (!e.name || e.disabled || e.type === "file" || e.type === "submit") { return; }
      if (!all && SKIP_IN_DRAFT[e.name]) { return; }
      if ((e.type === "radio" || e.type === "checkbox") && !e.checked) { return; }
      out.push([e.name, e.value]);
    });
    return out;
  }

  function fill(pairs) {
    pairs.forEach(function (kv) {
      if (SKIP_IN_DRAFT[kv[0]]) { return; }
      var els = form.querySelectorAll('[name="' + kv[0].replace(/["\\]/g, "") + '"]');
      Array.prototype.forEach.call(els, function (e) {
        if (e.type === "radio" || e.type === "checkbox") { e.checked = e.value === kv[1]; } else if (e.type !== "file") { e.value = kv[1]; }
      });
    });
  }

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

  // ------------------------------------------------------------------ the trial's page
  function trialPage(db) {
    var trial = card.dataset.trialId;
    var sid = form.elements.submission_id;
    if (sid) { sid.value = SawbenchDB.newId(); }  // a page kept on the device sends a new id each time
    try {
      var draft = JSON.parse(window.localStorage.getItem(draftKey(trial)) || "null");
      if (draft && draft.fields && form.dataset.fresh === "1") { fill(draft.fields); say(sendState, "Draft restored from this device (not saved yet)."); }
    } catch (e) { /* no draft */ }
    var keep = function () {
      try { window.localStorage.setItem(draftKey(trial), JSON.stringify({ saved: Date.now(), fields: formFields(false) })); } catch (e) { /* full */ }
    };
    form.addEventListener("input", keep);
    form.addEventListener("change", keep);
    form.addEventListener("submit", submit);
    if (!db) { return Promise.resolve(); }
    return Promise.all([db.queue(), db.all("refused"), db.all("sent"), db.meta("states"), db.meta("plan")]).then(function (v) {
      var queue = v[0], refused = v[1], sent = v[2], states = v[3], plan = v[4];
      showQueued(queue.filter(function (e) { return e.trial === trial; }));
      showUnsent(db, refused.filter(function (r) { return r.trial === trial; }));
      banner(queue, sent, states);
      if (body.dataset.fromCache && plan) { onDevice(plan, states, queue, trial); }
    });
  }

  function showQueued(mine) {
    var box = document.getElementById("waiting-entry");
    if (!box || !mine.length) { return; }
    var e = mine[mine.length - 1];
    box.textContent = "";
    box.appendChild(el("p", {}, "Waiting to send (entered on this device at " + clock(e.queued) + "):"));
    box.appendChild(valuesList(e));
    box.appendChild(el("p", {}, "It is sent by itself when the connection returns; do not enter it again."));
    box.hidden = false;
  }

  function showUnsent(db, mine) {
    var box = document.getElementById("unsent-entry");
    if (!box || !mine.length) { return; }
    var r = mine[mine.length - 1];
    box.textContent = "";
    box.appendChild(el("h2", {}, "Your unsent entry"));
    box.appendChild(el("p", {}, "Entered on this device at " + clock(r.queued) + ", not accepted when it was sent: " + answerText(r.answer) + "."));
    box.appendChild(valuesList(r));
    var again = el("button", { type: "button", "class": "button", id: "reapply" }, "Re-apply to the form");
    var drop = el("button", { type: "button", "class": "button", id: "discard" }, "Discard");
    again.addEventListener("click", function () {
      fill(r.fields);
      form.dataset.reapplied = r.id;
      var reason = form.elements.reason;
      if (reason && !reason.value) { reason.value = "entered on a device at " + clock(r.queued) + ", not accepted then (" + ((r.answer || {}).title || "refused") + ")"; }
      if (r.file && form.elements.log) {
        try { var dt = new DataTransfer(); dt.items.add(new File([r.file], r.fileName || "log")); form.elements.log.files = dt.files; } catch (e) { /* choose it again */ }
      }
      say(sendState, "Your unsent entry is in the form: check it and tap " + (document.getElementById("submit") || {}).textContent + ".");
    });
    drop.addEventListener("click", function () {
      db.del("refused", r.id).then(function () { box.hidden = true; refresh(); });
    });
    var row = el("p", { "class": "actions" });
    row.appendChild(again);
    row.appendChild(drop);
    box.appendChild(row);
    box.hidden = false;
  }

  // The controller-change warning from what this device entered last (queued or sent) and the campaign's last record.
  function banner(queue, sent, states) {
    var b = document.getElementById("controller-switch");
    var detail = document.getElementById("switch-detail");
    if (!b || !detail) { return; }
    var mine = queue.map(function (e) { return { trial: e.trial, controller: e.controller, when: e.queued }; })
      .concat(sent).sort(function (x, y) { return x.when - y.when; });
    if (!mine.length) { return; }  // nothing entered here yet: the server's word stands
    var now = card.dataset.controller, last = mine[mine.length - 1];
    // the server's word on the campaign's last record, unless this page is the device's older copy
    var other = body.dataset.fromCache && states && states.last ? { controller: states.last[0], trial: states.last[1] } :
      (b.dataset.campaignLast ? { controller: b.dataset.campaignLast, trial: b.dataset.campaignLastTrial } : null);
    var lines = [], mineDiffers = last.controller !== now;
    if (mineDiffers) { lines.push("Last recorded from this device: " + last.controller + " (" + last.trial + ")."); }
    if (other && other.controller !== now && (!mineDiffers || other.controller !== last.controller)) {
      lines.push("Last recorded in the campaign: " + other.controller + " (" + other.trial + ").");
    }
    b.hidden = !lines.length;
    if (lines.length) { detail.textContent = lines.join(" "); }
  }

  // A page shown from the device's copy: say what the device knows that the copy cannot.
  function onDevice(plan, states, queue, trial) {
    var st = SawbenchDB.provisional(states ? states.states : {}, queue);
    var eff = SawbenchDB.effective(plan, st).status[trial];
    var note = document.getElementById("device-note");
    var shown = Number(card.dataset.version);
    if (!eff || !note) { return; }
    var left = SawbenchDB.runQueue(plan, st, null).length;
    var pos = document.getElementById("to-run");
    if (pos) { pos.textContent = String(left); }
    if (eff.status === "not_run" && eff.skippedBy) {
      say(note, "On this device: not run by the stop rule (" + eff.skippedBy + " fell" + (st[eff.skippedBy] && st[eff.skippedBy][4] ? ", waiting to send" : "") + ").");
    } else if (!eff.queued && eff.version > shown) {
      say(note, "Recorded meanwhile (version " + eff.version + ", " + eff.status.replace("_", " ") + "): this page was kept on the device before; open it with the connection to correct it.");
      var button = document.getElementById("submit");
      if (button) { button.disabled = true; }
    }
  }

  var sending = false, native = false;
  function submit(ev) {
    if (native) { return; }
    ev.preventDefault();
    if (sending) { return; }  // a double tap sends once
    sending = true;
    var button = document.getElementById("submit");
    if (button) { button.disabled = true; }
    var file = form.querySelector("input[type=file]");
    var f = file && file.files && file.files.length ? file.files[0] : null;
    var entry = { id: form.elements.submission_id.value, url: form.action, fields: formFields(true), trial: card.dataset.trialId,
                  controller: card.dataset.controller, queued: Date.now(), tab: tab, file: f, fileName: f ? f.name : "",
                  reapplied: form.dataset.reapplied || "" };
    say(sendState, "Sending…");
    dbp.then(function (db) {
      if (!db) {  // no storage on this device: send it directly, or say it was not sent
        return SawbenchDB.send(entry).then(function (res) {
          if (res.kind === "stored") { window.location.assign("/next?done=" + encodeURIComponent(entry.id)); return; }
          if (res.kind === "refused") { nativeSubmit(); return; }
          sending = false;
          if (button) { button.disabled = false; }
          say(sendState, "Not sent: no connection, and this browser cannot keep it. Keep this page open and tap the button again when the connection returns.");
        });
      }
      return db.put("queue", entry).then(function () {
        dropDraft(entry.trial);
        wantSync();
        return ask("flush");
      }).then(function (answer) {
        if (answer && answer.busy) { return [entry, null]; }  // behind entries being sent: it waits its turn
        return Promise.all([db.get("queue", entry.id), db.get("refused", entry.id)]);
      }).then(function (v) {
        if (v[0]) { window.location.assign("/next?queued=" + encodeURIComponent(entry.id)); return; }  // waits on the device
        if (!v[1]) { window.location.assign("/next?done=" + encodeURIComponent(entry.id)); return; }
        var status = v[1].status;
        if (status === 409 || status === 422) {  // the server's page shows why, next to the fields
          return db.del("refused", entry.id).then(nativeSubmit);
        }
        window.location.reload();  // an expired form or another refusal: the values wait as the unsent entry
      });
    });
  }

  function nativeSubmit() {
    native = true;
    HTMLFormElement.prototype.submit.call(form);  // the button is named "submit"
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

  // ------------------------------------------------------------------ someone else records the open trial
  function watch(db) {
    if (!card || !card.dataset.stateUrl) { return; }
    var banner = document.getElementById("live-conflict");
    fetch(card.dataset.stateUrl, { credentials: "same-origin", cache: "no-store" })
      .then(function (r) { reachable = true; return r.ok ? r.json() : null; }, function () { reachable = false; return null; })
      .then(function (s) {
        if (!s || String(s.version) === card.dataset.version || !banner || !db) { return; }
        return Promise.all([db.queue(), db.all("sent")]).then(function (v) {
          var ours = v[0].some(function (e) { return e.trial === s.trial_id; }) ||
            v[1].some(function (x) { return x.trial === s.trial_id && x.version === s.version; });
          if (ours) { return; }  // this device's own entry, not someone else's
          banner.textContent = "This trial was just recorded elsewhere (version " + s.version + ", " + s.status.replace("_", " ") +
            "). Submitting now will show you that record instead of storing yours.";
          banner.hidden = false;
        });
      }).then(refresh);
  }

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
  dbp.then(function (db) {
    if (db && !body.dataset.fromCache) {  // the server's scope of Next, for the device to follow offline
      db.setMeta("scope", { test: body.dataset.scopeTest || "", controller: body.dataset.scopeController || "" });
    }
    var work = [flashQueued(db), trialList(db), refresh()];
    if (form && card) { work.push(trialPage(db)); }
    return Promise.all(work).then(function () {
      body.dataset.ready = "1";
      return ask("flush");
    }).then(function () {
      refresh();
      if (worker && worker.controller) { ask("sync-campaign"); }
      window.setInterval(function () {
        dbp.then(function (d) { return d ? d.queue() : []; }).then(function (q) { if (q.length) { ask("flush").then(refresh); } });
        watch(db);
      }, POLL_MS);
    });
  });
})();
