// What the layout tests measure on a page, in CSS pixels (run with page.evaluate).
() => {
  const folded = e => {  // inside a closed <details>, and not its summary
    for (let d = e.parentElement && e.parentElement.closest("details"); d; d = d.parentElement && d.parentElement.closest("details")) {
      const summary = d.querySelector(":scope > summary");
      if (!d.open && !(summary && summary.contains(e))) return true;
    }
    return false;
  };
  const visible = e => { const r = e.getBoundingClientRect(); const s = getComputedStyle(e);
    return r.width > 0 && r.height > 0 && s.visibility !== "hidden" && !e.closest("[hidden]") && !folded(e); };
  const name = e => e.id ? "#" + e.id : e.tagName.toLowerCase() + (e.className ? "." + String(e.className).split(" ")[0] : "") +
    "[" + (e.textContent || e.value || "").trim().slice(0, 30) + "]";
  const targets = [...document.querySelectorAll("a[href], button, input:not([type=hidden]), select, summary, label.choice")]
    .filter(visible).map(e => {
      const t = e.matches("input[type=radio], input[type=checkbox]") ? (e.closest("label") || e) : e;
      const r = t.getBoundingClientRect();
      return { name: name(t), width: Math.round(r.width * 10) / 10, height: Math.round(r.height * 10) / 10 };
    });
  const texts = [...document.querySelectorAll("label, legend, dt, summary, .hint, .req, .note, .position, p, li, td, th, dd, button, a")]
    .filter(visible).filter(e => [...e.childNodes].some(n => n.nodeType === 3 && n.textContent.trim()))
    .map(e => ({ name: name(e), px: parseFloat(getComputedStyle(e).fontSize) }));
  const box = sel => { const e = document.querySelector(sel); if (!e || !visible(e)) return null;
    const r = e.getBoundingClientRect(); return { top: r.top, bottom: r.bottom, left: r.left, right: r.right }; };
  // anything drawn past the right edge (a row clipped by overflow: hidden would not widen the page)
  const outside = [...document.querySelectorAll("main *, header *")].filter(visible)
    .filter(e => e.getBoundingClientRect().right > innerWidth + 0.5 && !e.closest(".scroll")).map(name);
  return { targets, texts, outside, scrollWidth: document.scrollingElement.scrollWidth, viewport: [innerWidth, innerHeight],
           boxes: Object.fromEntries(["#submit", "#settings", "#field-status", "#flash", "#stop-notice", "#controller-switch",
                                      "#trial-id", "#field-fell", "#energy-state", "#undo", "#error-summary"].map(s => [s, box(s)])) };
}
