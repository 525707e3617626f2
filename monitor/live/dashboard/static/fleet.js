/* vibscreen dashboard, the fleet page: every screen, worst first, live over server-sent events. */
"use strict";
(function () {
  const body = document.querySelector("#fleet tbody");
  const summary = document.getElementById("summary");
  const empty = document.getElementById("empty");
  const monitorBox = document.getElementById("monitor-alerts");
  const COLS = ["screen", "alert", "state", "location", "health (model ± σ)", "paper Eq. 13", "load (× nominal)", "last data"];
  let connected = false;

  function cell(tr, i, content, cls) {
    const td = VS.el("td", null, cls);
    td.dataset.label = COLS[i];
    if (content instanceof Node) td.appendChild(content); else td.textContent = content;
    tr.appendChild(td);
  }

  function row(r, live) {
    const tr = VS.el("tr", null, r.level ? "level-" + r.level : "");
    tr.dataset.screen = r.id;
    tr.dataset.level = r.level || "none";
    tr.dataset.last = r.last_data === null ? "" : String(r.last_data);
    const a = VS.el("a", r.id);
    a.href = "/screen?id=" + encodeURIComponent(r.id);
    cell(tr, 0, a);
    const alerts = r.level ? r.level + (r.alerts.length ? " (" + r.alerts.join(", ") + ")" : "") : "none";
    cell(tr, 1, VS.badge(alerts, r.level || "none"));
    cell(tr, 2, VS.badge(r.state, r.state.replace(" ", "-")));
    cell(tr, 3, VS.where(r.location, r.side));
    cell(tr, 4, VS.health(r), "num");
    cell(tr, 5, VS.pct(r.health_paper) + (r.location_paper ? " " + r.location_paper : ""), "num");
    cell(tr, 6, r.mass_factor === null ? "–" : VS.num(r.mass_factor, 2), "num");
    cell(tr, 7, VS.utc(r.last_data) + (live && r.age_s !== null ? " (" + VS.age(r.age_s) + ")" : ""), "num");
    return tr;
  }

  function render(doc) {
    const frag = document.createDocumentFragment();
    doc.rows.forEach((r) => frag.appendChild(row(r, doc.live)));
    body.replaceChildren(frag);
    empty.hidden = doc.rows.length > 0;
    const alarms = doc.rows.filter((r) => r.level === "alarm" || r.level === "critical").length;
    const warnings = doc.rows.filter((r) => r.level === "warning").length;
    summary.textContent = doc.rows.length + " screen(s): " + alarms + " in alarm, " + warnings + " warning"
      + (doc.live ? "" : " (replay)") + (connected ? " · connected" : " · reconnecting…");
    monitorBox.hidden = doc.monitor_alerts.length === 0;
    monitorBox.replaceChildren(...doc.monitor_alerts.map((m) => VS.el("div", "monitor: " + m.message)));
  }

  VS.stream("/events/fleet", render, (ok) => { connected = ok; if (!ok) summary.textContent = "reconnecting…"; });
})();
