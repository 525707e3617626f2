/* vibscreen dashboard: helpers both pages share. Text from data only ever goes in through textContent. */
"use strict";
const VS = {
  pct(v, digits) { return v === null || v === undefined ? "–" : (100 * v).toFixed(digits === undefined ? 1 : digits) + " %"; },
  num(v, digits) { return v === null || v === undefined ? "–" : Number(v).toFixed(digits); },
  utc(t) { return t === null || t === undefined ? "–" : new Date(t * 1000).toISOString().replace("T", " ").slice(0, 19); },
  age(s) {
    if (s === null || s === undefined) return "";
    if (s < 90) return s.toFixed(0) + " s ago";
    if (s < 5400) return (s / 60).toFixed(0) + " min ago";
    return (s / 3600).toFixed(1) + " h ago";
  },
  el(tag, text, cls) {
    const e = document.createElement(tag);
    if (text !== undefined && text !== null) e.textContent = String(text);
    if (cls) e.className = cls;
    return e;
  },
  badge(text, cls) { return VS.el("span", text, "badge " + cls); },
  health(row) {
    if (row.health === null || row.health === undefined) return "–";
    const s = row.health_sigma === null || row.health_sigma === undefined ? "" : " ± " + (100 * row.health_sigma).toFixed(1);
    return (100 * row.health).toFixed(1) + s + " %";
  },
  where(loc, side) { return loc ? loc + (side ? " (" + side + ")" : "") : "–"; },
  stream(url, onData, onStatus) {
    const src = new EventSource(url);
    src.onmessage = (ev) => { onStatus(true, false); onData(JSON.parse(ev.data)); };
    src.onerror = () => onStatus(false, src.readyState === EventSource.CLOSED);
    return src;
  },
};
