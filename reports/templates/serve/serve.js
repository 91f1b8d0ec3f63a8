// sawbench serve: conveniences only; every page works without this script.
(function () {
  "use strict";
  var card = document.getElementById("trial");
  var form = document.getElementById("outcome-form");
  if (form) {
    // one submission per click: a double tap must not send the form twice
    form.addEventListener("submit", function () {
      var button = document.getElementById("submit");
      if (button) { window.setTimeout(function () { button.disabled = true; }, 0); }
    });
  }
  if (!card || !card.dataset.stateUrl) { return; }
  var shown = card.dataset.version;
  var banner = document.getElementById("live-conflict");
  function check() {
    fetch(card.dataset.stateUrl, { credentials: "same-origin", cache: "no-store" })
      .then(function (r) { return r.ok ? r.json() : null; })
      .then(function (s) {
        if (!s || String(s.version) === shown || !banner) { return; }
        banner.textContent = "This trial was just recorded elsewhere (version " + s.version + ", " + s.status +
          "). Submitting now will show you that record instead of storing yours.";
        banner.hidden = false;
      })
      .catch(function () { /* the lab network dropped a poll: try again next time */ });
  }
  window.setInterval(check, 4000);
})();
