// sawbench serve: the service worker. Plain JavaScript, no build step.
//
// - Keeps the app shell (stylesheet, scripts) and every page of the campaign in the cache:
//   /offline/manifest.json says the campaign's offline version; when it differs from the kept
//   one, /offline/pages.json?part=K are fetched into a new cache that replaces the old one.
// - Navigations go to the network first; with no answer, the kept page is shown (marked
//   data-from-cache), and /next is chosen on the device from the kept plan, the last states
//   and the entries still waiting (so no tab is sent to a trial its own entries have not settled).
// - Entries wait in IndexedDB (db.js) and are sent by this worker, oldest first, on Background
//   Sync where the browser has it, and whenever a page asks (every page does on load and while open).
/* global SawbenchDB */
"use strict";
importScripts("/static/db.js");

var SHELL_VERSION = "__SHELL_VERSION__";
var SHELL_CACHE = "sawbench-shell-" + SHELL_VERSION;
var SHELL_URLS = ["/static/serve.css", "/static/serve.js", "/static/entry.js", "/static/db.js"];
var NETWORK_WAIT_MS = 6000;  // a navigation waits this long for the server before the kept page is shown
var owner = "sw-" + SawbenchDB.newId();
// the campaign this worker keeps (one per origin: `sawbench serve` serves one campaign folder)
var CAMPAIGN = new URL(self.location.href).searchParams.get("campaign") || "";
var dbs = {};
var syncing = {};

function dbOf(campaign) {
  if (!dbs[campaign]) { dbs[campaign] = SawbenchDB.open(campaign); }
  return dbs[campaign];
}

self.addEventListener("install", function (ev) {
  ev.waitUntil(caches.open(SHELL_CACHE).then(function (c) { return c.addAll(SHELL_URLS); })
    .then(function () { return self.skipWaiting(); }));
});

self.addEventListener("activate", function (ev) {
  ev.waitUntil(caches.keys().then(function (keys) {
    return Promise.all(keys.filter(function (k) { return k.indexOf("sawbench-shell-") === 0 && k !== SHELL_CACHE; })
      .map(function (k) { return caches.delete(k); }));
  }).then(function () { return self.clients.claim(); }));
});

// ------------------------------------------------------------------ the pages kept on the device
function pageKey(url) {  // a trial's page is kept under its decoded path, without the query
  try { return decodeURIComponent(url.pathname); } catch (e) { return url.pathname; }
}

function withTimeout(p, ms) {
  return new Promise(function (resolve, reject) {
    var t = setTimeout(function () { reject(new Error("no answer")); }, ms);
    p.then(function (v) { clearTimeout(t); resolve(v); }, function (e) { clearTimeout(t); reject(e); });
  });
}

function pagesCache(campaign) {
  return dbOf(campaign).then(function (db) { return db.meta("pages"); })
    .then(function (m) { return m ? caches.open(m.cache).then(function (c) { return { cache: c, meta: m }; }) : null; });
}

function kept(campaign, key) {
  return pagesCache(campaign).then(function (pc) {
    if (!pc) { return null; }
    return pc.cache.match(key).then(function (r) {
      return r ? r.text().then(function (html) { return page(html.replace("<body ", "<body data-from-cache=\"1\" "), pc.meta); }) : null;
    });
  });
}

function page(html, meta) {
  var headers = { "Content-Type": "text/html; charset=utf-8" };
  Object.keys(meta.headers || {}).forEach(function (k) { headers[k] = meta.headers[k]; });
  return new Response(html, { status: 200, headers: headers });
}

function offlinePage(campaign) {
  return kept(campaign, "/offline").then(function (r) {
    return r || new Response("Not available offline: this page needs the connection.", { status: 503,
      headers: { "Content-Type": "text/plain; charset=utf-8" } });
  });
}

// Fetch the pages of a new offline version into a new cache; the old one is removed once it is complete.
function syncCampaign(campaign, tellAll) {
  if (syncing[campaign]) { return syncing[campaign]; }
  var report = function (m) { m.campaign = campaign; tellAll(m); };
  var db;
  syncing[campaign] = dbOf(campaign).then(function (d) { db = d; return db.meta("pages"); }).then(function (have) {
    return fetch("/offline/manifest.json", { credentials: "same-origin", cache: "no-store" }).then(function (r) {
      if (!r.ok) { throw new Error("manifest " + r.status); }
      return r.json();
    }).then(function (man) {
      if (have && have.version === man.version && have.complete) { return have; }
      var name = "sawbench-pages-" + campaign + "-" + man.version;
      return caches.open(name).then(function (cache) {
        var headers = null;
        function part(k) {
          if (k >= man.parts) { return Promise.resolve(); }
          return fetch("/offline/pages.json?part=" + k, { credentials: "same-origin", cache: "no-store" })
            .then(function (r) { if (!r.ok) { throw new Error("pages " + r.status); } headers = headers || pick(r.headers); return r.json(); })
            .then(function (doc) {
              return Promise.all(Object.keys(doc.pages).map(function (key) {
                return cache.put(key, new Response(doc.pages[key], { headers: { "Content-Type": "text/html; charset=utf-8" } }));
              }));
            }).then(function () { report({ type: "saving", done: Math.min(man.trials, (k + 1) * Math.ceil(man.trials / man.parts)), of: man.trials }); return part(k + 1); });
        }
        return fetch("/offline/campaign.json", { credentials: "same-origin", cache: "no-store" })
          .then(function (r) { if (!r.ok) { throw new Error("campaign " + r.status); } return r.json(); })
          .then(function (plan) { return db.setMeta("plan", plan); })
          .then(function () { return part(0); })
          .then(function () {
            var meta = { version: man.version, cache: name, complete: true, headers: headers, saved: Date.now() };
            return db.setMeta("pages", meta).then(function () { return meta; });
          });
      }).then(function (meta) {
        return caches.keys().then(function (keys) {
          return Promise.all(keys.filter(function (k) { return k.indexOf("sawbench-pages-" + campaign + "-") === 0 && k !== meta.cache; })
            .map(function (k) { return caches.delete(k); }));
        }).then(function () { return meta; });
      });
    });
  }).then(function (meta) { report({ type: "saved", version: meta.version }); return meta; },
           function (e) { report({ type: "save-failed", error: String(e) }); })
    .then(function (v) { delete syncing[campaign]; return v; });
  return syncing[campaign];
}

function pick(headers) {  // the security headers of the server's answers, for the pages shown from the cache
  var out = {};
  ["content-security-policy", "x-content-type-options", "x-frame-options", "referrer-policy"].forEach(function (k) {
    if (headers.get(k)) { out[k] = headers.get(k); }
  });
  return out;
}

// The states of the campaign as the server last told them (an ETag saves sending them again).
function refreshStates(campaign) {
  return dbOf(campaign).then(function (db) {
    return db.meta("states").then(function (old) {
      var headers = old && old.etag ? { "If-None-Match": old.etag } : {};
      return fetch("/offline/states.json", { credentials: "same-origin", cache: "no-store", headers: headers })
        .then(function (r) {
          if (r.status === 304 || !r.ok) { return old; }
          return r.json().then(function (doc) {
            var now = { etag: r.headers.get("ETag"), count: doc.count, last: doc.last, states: doc.states, when: Date.now() };
            return db.setMeta("states", now).then(function () { return refreshChanged(campaign, old, now); }).then(function () { return now; });
          });
        }, function () { return old; });
    });
  });
}

// Pages of trials recorded since they were kept are fetched again (a handful at a time, while online).
function refreshChanged(campaign, old, now) {
  if (!old) { return Promise.resolve(); }
  var changed = Object.keys(now.states).filter(function (id) {
    return !old.states[id] || old.states[id][0] !== now.states[id][0];
  }).slice(0, 50);
  return pagesCache(campaign).then(function (pc) {
    if (!pc) { return null; }
    return changed.reduce(function (p, id) {
      return p.then(function () {
        return fetch("/trial/" + encodeURIComponent(id), { credentials: "same-origin", cache: "no-store" })
          .then(function (r) { return r.ok ? r.text().then(function (h) { return pc.cache.put("/trial/" + id, new Response(h, { headers: { "Content-Type": "text/html; charset=utf-8" } })); }) : null; },
                function () { return null; });
      });
    }, Promise.resolve());
  });
}

// ------------------------------------------------------------------ sending
function tell(message) {
  return self.clients.matchAll({ includeUncontrolled: true, type: "window" }).then(function (cs) {
    cs.forEach(function (c) { c.postMessage(message); });
  });
}

var flushing = null, again = false;
function flush(campaign) {  // one flush at a time; a request meanwhile runs one more after it
  if (flushing) { again = true; return flushing; }
  flushing = sendAll(campaign).then(function (left) {
    flushing = null;
    if (again) { again = false; return flush(campaign); }
    return left;
  }, function (e) { flushing = null; again = false; throw e; });
  return flushing;
}

function sendAll(campaign) {
  return dbOf(campaign).then(function (db) {
    return SawbenchDB.flush(db, owner, function (kind, entry, res) {
      tell({ type: kind, campaign: campaign, id: entry.id, trial: entry.trial, tab: entry.tab || "", answer: res.answer,
             status: res.status });
    }).then(function (left) {
      tell({ type: "queue", campaign: campaign, waiting: left, offline: left > 0 && SawbenchDB.flush.unreachable });
      return left;
    });
  });
}

self.addEventListener("sync", function (ev) {
  var m = /^sawbench-send:(.+)$/.exec(ev.tag);
  if (!m) { return; }
  ev.waitUntil(flush(m[1]).then(function (left) { if (left) { throw new Error(left + " entries still waiting"); } }));
});

self.addEventListener("message", function (ev) {
  var d = ev.data || {};
  var reply = ev.ports && ev.ports[0] ? function (v) { ev.ports[0].postMessage(v); } : function () {};
  if (d.campaign !== CAMPAIGN) { return; }
  if (d.type === "claim") {
    ev.waitUntil(self.clients.claim());
  } else if (d.type === "flush") {
    // earlier entries are being sent: do not wait. With ``wait`` (an entry with nothing queued
    // before it) the flush under way ends soon and the one it runs after it sends the entry
    if (flushing && !d.wait) { again = true; reply({ busy: true }); return; }
    ev.waitUntil(flush(d.campaign).then(function (left) { reply({ waiting: left }); }, function (e) { reply({ error: String(e) }); }));
  } else if (d.type === "sync-campaign") {
    ev.waitUntil(refreshStates(d.campaign).then(function () { return syncCampaign(d.campaign, tell); })
      .then(function (meta) { reply({ saved: !!meta }); }));
  } else if (d.type === "states") {
    ev.waitUntil(refreshStates(d.campaign).then(function (s) { reply({ states: !!s }); }));
  }
});

// ------------------------------------------------------------------ answering the pages
function nextOnDevice(campaign, url) {
  return dbOf(campaign).then(function (db) {
    return Promise.all([db.meta("plan"), db.meta("states"), db.queue(), db.meta("scope")]).then(function (v) {
      var plan = v[0], states = v[1], queue = v[2], scope = v[3] || {};
      if (!plan) { return offlinePage(campaign); }
      if (url.searchParams.has("test") || url.searchParams.has("controller")) {  // a scope chosen: as the server does
        scope = { test: plan.tests.indexOf(url.searchParams.get("test")) >= 0 ? url.searchParams.get("test") : "",
                  controller: plan.controllers.indexOf(url.searchParams.get("controller")) >= 0 ? url.searchParams.get("controller") : "" };
        db.setMeta("scope", scope);
      }
      var st = SawbenchDB.provisional(states ? states.states : {}, queue);
      var first = Number(url.searchParams.get("from")), last = Number(url.searchParams.get("to"));
      var ranged = url.searchParams.has("from") && url.searchParams.has("to");  // a printed sheet's page
      var left = SawbenchDB.runQueue(plan, st, ranged ? null : scope).filter(function (t) {
        return !ranged || (t.order >= first && t.order <= last);
      });
      var keep = ["done", "queued"].filter(function (k) { return url.searchParams.get(k); })
        .map(function (k) { return k + "=" + encodeURIComponent(url.searchParams.get(k)); }).join("&");
      if (!left.length) { return kept(campaign, "/").then(function (r) { return r || offlinePage(campaign); }); }
      return Response.redirect("/trial/" + encodeURIComponent(left[0].id) + (keep ? "?" + keep : ""), 303);
    });
  });
}

function navigate(request) {
  var url = new URL(request.url);
  var campaign = CAMPAIGN;
  return Promise.resolve().then(function () {
    var local = url.pathname === "/next" ? dbOf(campaign).then(function (db) { return db.queue(); }) : Promise.resolve([]);
    return local.then(function (queue) {
      if (queue.length) { return nextOnDevice(campaign, url); }  // the server does not know these entries yet
      return withTimeout(fetch(request), NETWORK_WAIT_MS).then(function (r) {
        if (r.ok && r.type === "basic" && !url.search && /^\/trial\/[^/]+$/.test(url.pathname)) {
          var copy = r.clone();
          pagesCache(campaign).then(function (pc) { if (pc) { return copy.text().then(function (h) { return pc.cache.put(pageKey(url), new Response(h, { headers: { "Content-Type": "text/html; charset=utf-8" } })); }); } });
        }
        return r;
      }, function () {
        if (url.pathname === "/next") { return nextOnDevice(campaign, url); }
        var key = /^\/trials$/.test(url.pathname) ? "/trials" : pageKey(url);
        return kept(campaign, key).then(function (r) { return r || offlinePage(campaign); });
      });
    });
  });
}

self.addEventListener("fetch", function (ev) {
  var req = ev.request;
  var url = new URL(req.url);
  if (url.origin !== self.location.origin || req.method !== "GET" || !CAMPAIGN) { return; }
  if (url.pathname.indexOf("/static/") === 0) {
    ev.respondWith(caches.open(SHELL_CACHE).then(function (c) {
      return c.match(url.pathname).then(function (hit) { return hit || fetch(req); });
    }));
    return;
  }
  if (req.mode === "navigate") { ev.respondWith(navigate(req)); }
});
