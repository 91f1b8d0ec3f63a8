// sawbench serve: a trial's page. The draft of its form, Record (the entry into the device's queue),
// the entry waiting or refused for this trial, the controller-change warning from what this device
// entered last, and what a page kept on the device cannot know. Loaded after serve.js, which it
// uses (window.SawbenchPage); every page also works without it.
/* global SawbenchDB, SawbenchPage */
(function () {
  "use strict";
  var P = SawbenchPage;
  var body = document.body, el = P.el, say = P.say, clock = P.clock, valuesList = P.valuesList;
  var form = document.getElementById("outcome-form");
  var card = document.getElementById("trial");
  var sendState = document.getElementById("send-state");
  var SKIP_IN_DRAFT = { csrf: 1, version: 1, submission_id: 1 };
  if (!form || !card) { return; }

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

  function trialPage(db) {
    var trial = card.dataset.trialId;
    var sid = form.elements.submission_id;
    if (sid) { sid.value = SawbenchDB.newId(); }  // a page kept on the device sends a new id each time
    try {
      var draft = JSON.parse(window.localStorage.getItem(P.draftKey(trial)) || "null");
      if (draft && draft.fields && form.dataset.fresh === "1") { fill(draft.fields); say(sendState, "Draft restored from this device (not saved yet)."); }
    } catch (e) { /* no draft */ }
    var keep = function () {
      try { window.localStorage.setItem(P.draftKey(trial), JSON.stringify({ saved: Date.now(), fields: formFields(false) })); } catch (e) { /* full */ }
    };
    form.addEventListener("input", keep);
    form.addEventListener("change", keep);
    form.addEventListener("submit", submit);
    var log = form.elements.log, energy = document.getElementById("energy-text");
    if (log && energy) {  // the walk's energy: say which log goes with the entry
      var before = energy.textContent;
      log.addEventListener("change", function () {
        energy.textContent = log.files && log.files.length ? "Energy: from " + log.files[0].name +
          " (computed when the entry is stored)" : before;
      });
    }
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
    box.appendChild(el("p", {}, "Entered on this device at " + clock(r.queued) + ", not accepted when it was sent: " + P.answerText(r.answer) + "."));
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
      db.del("refused", r.id).then(function () { box.hidden = true; P.refresh(); });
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
                  controller: card.dataset.controller, queued: Date.now(), tab: P.tab, file: f, fileName: f ? f.name : "",
                  reapplied: form.dataset.reapplied || "" };
    say(sendState, "Sending…");
    P.dbp.then(function (db) {
      if (!db) {  // no storage on this device: send it directly, or say it was not sent
        return SawbenchDB.send(entry).then(function (res) {
          if (res.kind === "stored") { window.location.assign("/next?done=" + encodeURIComponent(entry.id)); return; }
          if (res.kind === "refused") { nativeSubmit(); return; }
          sending = false;
          if (button) { button.disabled = false; }
          say(sendState, "Not sent: no connection, and this browser cannot keep it. Keep this page open and tap the button again when the connection returns.");
        });
      }
      var ahead = 0;
      return db.queue().then(function (q) {
        ahead = q.length;
        return db.put("queue", entry);
      }).then(function () {
        P.dropDraft(entry.trial);
        P.wantSync();
        // nothing queued before it: a send under way (the page's own on load) ends soon, and
        // the entry is answered as recorded, not as kept on the device
        return P.ask("flush", { wait: ahead === 0 });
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

  // ------------------------------------------------------------------ someone else records the open trial
  function watch(db) {
    if (!card || !card.dataset.stateUrl) { return; }
    var banner = document.getElementById("live-conflict");
    fetch(card.dataset.stateUrl, { credentials: "same-origin", cache: "no-store" })
      .then(function (r) { P.reachable(true); return r.ok ? r.json() : null; }, function () { P.reachable(false); return null; })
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
      }).then(P.refresh);
  }

  P.hooks.push(function (db) { return trialPage(db); });
  P.polls.push(watch);
})();
