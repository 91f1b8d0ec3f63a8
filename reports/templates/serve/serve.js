// sawbench serve: what a flaky lab network needs; every page also works without this script.
//
// - A draft of the open form is kept in this browser (localStorage, per campaign, trial and
//   record version) and restored after a reload or a crash; it is removed once the server
//   confirms the save.
// - Submitting sends the form with fetch. When the network is down (or the server is
//   restarting) the entry is queued in localStorage and sent again on the "online" event and
//   every few seconds; the form's submission_id makes the server record it once however
//   often it arrives.
// - The header shows online / offline / queued; an open trial warns when someone else
//   records it.
(function () {
  "use strict";
  var campaign = document.body.dataset.campaign || "";
  var QUEUE_KEY = "sawbench:queue:" + campaign;
  var DRAFT_PREFIX = "sawbench:draft:";
  var RETRY_MS = 4000;
  var SKIP_IN_DRAFT = { csrf: 1, version: 1, submission_id: 1 };

  var net = document.getElementById("net-state");
  var form = document.getElementById("outcome-form");
  var card = document.getElementById("trial");
  var sendState = document.getElementById("send-state");
  var queueNote = document.getElementById("queue-note");
  var reachable = navigator.onLine;
  var flushing = false;

  function load(key, fallback) {
    try { var v = window.localStorage.getItem(key); return v ? JSON.parse(v) : fallback; } catch (e) { return fallback; }
  }
  function save(key, value) {
    try { window.localStorage.setItem(key, JSON.stringify(value)); return true; } catch (e) { return false; }
  }
  function drop(key) { try { window.localStorage.removeItem(key); } catch (e) { /* storage unavailable */ } }

  function queue() { return load(QUEUE_KEY, []); }

  function refresh() {
    if (!net) { return; }
    var n = queue().length;
    var online = reachable && navigator.onLine;
    net.hidden = false;
    net.className = "net " + (n ? "queued" : online ? "online" : "offline");
    net.textContent = (online ? "online" : "offline") + (n ? " · " + n + " queued" : "");
    net.title = n ? n + " entr" + (n === 1 ? "y" : "ies") + " saved on this device, not yet sent" : "";
  }

  function say(el, text) { if (el) { el.textContent = text; el.hidden = !text; } }

  // ------------------------------------------------------------------ drafts
  function draftKey() { return DRAFT_PREFIX + form.dataset.draftKey; }

  function fields(all) {
    var out = [];
    Array.prototype.forEach.call(form.elements, function (el) {
      if (!el.name || el.disabled || el.type === "file" || el.type === "submit") { return; }
      if (!all && SKIP_IN_DRAFT[el.name]) { return; }
      if ((el.type === "radio" || el.type === "checkbox") && !el.checked) { return; }
      out.push([el.name, el.value]);
    });
    return out;
  }

  function restoreDraft() {
    var draft = load(draftKey(), null);
    if (!draft || !draft.fields || form.dataset.fresh !== "1") { return; }
    draft.fields.forEach(function (kv) {
      var els = form.querySelectorAll('[name="' + kv[0].replace(/["\\]/g, "") + '"]');
      Array.prototype.forEach.call(els, function (el) {
        if (el.type === "radio" || el.type === "checkbox") { el.checked = el.value === kv[1]; } else { el.value = kv[1]; }
      });
    });
    say(sendState, "Draft restored from this device (not saved yet).");
  }

  function dropDraftsOf(trialId) {
    var prefix = DRAFT_PREFIX + campaign + "|" + trialId + "|";
    try {
      for (var i = window.localStorage.length - 1; i >= 0; i--) {
        var k = window.localStorage.key(i);
        if (k && k.indexOf(prefix) === 0) { window.localStorage.removeItem(k); }
      }
    } catch (e) { /* storage unavailable */ }
  }

  // ------------------------------------------------------------------ sending and the queue
  function send(entry) {
    var body = new FormData();
    entry.fields.forEach(function (kv) { body.append(kv[0], kv[1]); });
    return fetch(entry.url, { method: "POST", body: body, credentials: "same-origin", cache: "no-store", redirect: "follow" })
      .then(function (r) {
        reachable = true;
        if (r.ok && r.redirected) { return { kind: "stored", url: r.url }; }
        if (r.status >= 500) { return { kind: "retry", status: r.status }; }
        return { kind: "answer", status: r.status };
      }, function () { reachable = false; return { kind: "retry", status: 0 }; });
  }

  function enqueue(entry) {
    var q = queue().filter(function (e) { return e.id !== entry.id; });
    q.push(entry);
    return save(QUEUE_KEY, q);
  }

  function dequeue(id) { save(QUEUE_KEY, queue().filter(function (e) { return e.id !== id; })); }

  function flush() {
    if (flushing) { return; }
    var q = queue();
    if (!q.length) { refresh(); return; }
    flushing = true;
    var entry = q[0];
    send(entry).then(function (res) {
      flushing = false;
      if (res.kind === "retry") { refresh(); return; }
      dequeue(entry.id);
      var here = card && card.dataset.trialId === entry.trial;
      if (res.kind === "stored") {
        dropDraftsOf(entry.trial);
        if (here) { window.location.assign(res.url); return; }
        say(queueNote, "Sent the entry for " + entry.trial + " that was waiting for the connection.");
      } else {
        say(queueNote, "The entry for " + entry.trial + " that was waiting was not accepted (answer " + res.status +
          "); open that trial to check it: its values are kept there as a draft.");
      }
      refresh();
      flush();
    });
  }

  if (form) {
    restoreDraft();
    form.addEventListener("input", function () { save(draftKey(), { saved: Date.now(), fields: fields(false) }); });
    form.addEventListener("change", function () { save(draftKey(), { saved: Date.now(), fields: fields(false) }); });
    var sending = false;
    var native = false;
    form.addEventListener("submit", function (ev) {
      var button = document.getElementById("submit");
      var file = form.querySelector("input[type=file]");
      if (native || (file && file.files && file.files.length)) {  // a log upload: the browser sends it
        if (button) { window.setTimeout(function () { button.disabled = true; }, 0); }
        return;
      }
      ev.preventDefault();
      if (sending) { return; }  // a double tap sends once
      sending = true;
      if (button) { button.disabled = true; }
      var entry = { id: form.elements.submission_id.value, url: form.action, fields: fields(true),
                    trial: card ? card.dataset.trialId : "", queued: Date.now() };
      say(sendState, "Sending…");
      send(entry).then(function (res) {
        if (res.kind === "stored") {
          dropDraftsOf(entry.trial);
          window.location.assign(res.url);
          return;
        }
        if (res.kind === "answer") {  // refused, a conflict, an expired form: let the page say so
          native = true;
          HTMLFormElement.prototype.submit.call(form);  // the button is named "submit"
          return;
        }
        sending = false;
        if (button) { button.disabled = false; }
        if (enqueue(entry)) {
          say(sendState, "Not sent yet: no connection. The entry is saved on this device and is sent by itself " +
            "when the connection returns; do not enter it again.");
        } else {
          say(sendState, "Not sent: no connection, and this browser cannot store it. Keep this page open and " +
            "tap Record again when the connection returns.");
        }
        refresh();
      });
    });
  }

  var flash = document.getElementById("flash");
  if (flash && flash.dataset.trialId) { dropDraftsOf(flash.dataset.trialId); }

  window.addEventListener("online", function () { reachable = true; refresh(); flush(); });
  window.addEventListener("offline", function () { reachable = false; refresh(); });
  window.setInterval(flush, RETRY_MS);
  refresh();
  flush();

  // ------------------------------------------------------------------ someone else records this trial
  if (!card || !card.dataset.stateUrl) { return; }
  var shown = card.dataset.version;
  var banner = document.getElementById("live-conflict");
  function check() {
    fetch(card.dataset.stateUrl, { credentials: "same-origin", cache: "no-store" })
      .then(function (r) { reachable = true; refresh(); return r.ok ? r.json() : null; })
      .then(function (s) {
        if (!s || String(s.version) === shown || !banner || queue().some(function (e) { return e.trial === s.trial_id; })) { return; }
        banner.textContent = "This trial was just recorded elsewhere (version " + s.version + ", " + s.status +
          "). Submitting now will show you that record instead of storing yours.";
        banner.hidden = false;
      })
      .catch(function () { reachable = false; refresh(); });
  }
  window.setInterval(check, 4000);
})();
