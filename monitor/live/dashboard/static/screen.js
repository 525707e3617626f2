/* vibscreen dashboard, one screen: cards, trend, smoothed signals, ellipses, alert history, live. */
"use strict";
(function () {
  const id = new URLSearchParams(location.search).get("id") || "";
  const $ = (s) => document.getElementById(s);
  $("title").textContent = id;
  document.title = id + " · vibscreen";
  const COLORS = { health: "#1457a8", band: "#8fb3e0", paper: "#e07b12", mass: "#6a3d9a", warning: "#b8860b", alarm: "#d2521b",
    x: "#1457a8", y: "#1e7b34", z: "#d2521b", theta_x: "#1457a8", theta_y: "#1e7b34", theta_z: "#d2521b" };
  const trend = { t: [], h: [], lo: [], hi: [], paper: [], mass: [] };
  let span = 43200, thresholds = { warning: 0.9, alarm: 0.7 };
  const charts = {};
  window.VS_CHARTS = charts;  // for the browser tests: each chart's data

  const width = (el) => Math.max(260, el.clientWidth - 2);
  const line = (label, color, extra) => Object.assign({ label: label, stroke: color, width: 1.5, spanGaps: false,
    points: { show: false } }, extra || {});

  function makeCharts() {
    const tEl = $("trend");
    charts.trend = new uPlot({
      width: width(tEl), height: 260, legend: { live: false }, tzDate: (ts) => uPlot.tzDate(new Date(ts * 1e3), "Etc/UTC"), scales: { x: { time: true }, h: { range: [0, 110] }, m: { range: [0, 2] } },
      series: [{}, line("health %", COLORS.health, { scale: "h", width: 2 }),
        line("−2σ", COLORS.band, { scale: "h", width: 1 }), line("+2σ", COLORS.band, { scale: "h", width: 1 }),
        line("paper Eq. 13 %", COLORS.paper, { scale: "h" }), line("material load ×", COLORS.mass, { scale: "m" }),
        line("warning", COLORS.warning, { scale: "h", width: 1, dash: [6, 4] }),
        line("alarm", COLORS.alarm, { scale: "h", width: 1, dash: [6, 4] })],
      axes: [{ label: "time (UTC)", space: 90, values: (u, ticks) => ticks.map((t) => new Date(t * 1e3).toISOString().slice(11, 19)) }, { scale: "h", label: "health %" }, { scale: "m", side: 1, label: "load ×", grid: { show: false } }],
    }, [[], [], [], [], [], [], [], []], tEl);
    for (const [key, chans, unit] of [["lin", ["x", "y", "z"], "mm"], ["rot", ["theta_x", "theta_y", "theta_z"], "mrad"]]) {
      const el = $("signals-" + key);
      charts[key] = new uPlot({
        width: width(el), height: 200, legend: { live: false }, scales: { x: { time: false } },
        series: [{ label: "s" }, ...chans.map((c) => line(c.replace("theta_", "θ") + " " + unit, COLORS[c]))],
        axes: [{ label: "seconds before the last sample" }, { label: unit }],
      }, [[], [], [], []], el);
    }
  }

  function addTrend(points, append) {
    if (!append) for (const k in trend) trend[k].length = 0;
    for (const p of points) {
      const [t, h, s, paper, mass] = p;
      trend.t.push(t);
      trend.h.push(h === null ? null : 100 * h);
      trend.lo.push(h === null || s === null ? null : 100 * (h - 2 * s));
      trend.hi.push(h === null || s === null ? null : 100 * (h + 2 * s));
      trend.paper.push(paper === null ? null : 100 * paper);
      trend.mass.push(mass);
    }
    const cut = trend.t.length ? trend.t[trend.t.length - 1] - span : 0;
    let n = 0;
    while (n < trend.t.length && trend.t[n] < cut) n++;
    if (n) for (const k in trend) trend[k].splice(0, n);
    const w = trend.t.map(() => 100 * thresholds.warning), a = trend.t.map(() => 100 * thresholds.alarm);
    charts.trend.setData([trend.t, trend.h, trend.lo, trend.hi, trend.paper, trend.mass, w, a]);
  }

  function card(label, value, sub) {
    const c = VS.el("div", null, "card");
    c.append(VS.el("div", label, "label"), VS.el("div", value, "value"));
    if (sub) c.append(VS.el("div", sub, "sub"));
    return c;
  }

  function cards(row, f) {
    const list = [card("state", row.state, f && f.reason ? f.reason : ""),
      card("active alert", row.level || "none", row.alerts.join(", ")),
      card("health (model)", VS.health(row), "location " + VS.where(row.location, row.side)),
      card("paper's estimate", VS.pct(row.health_paper), "Eq. 13; location " + (row.location_paper || "–"))];
    if (f) {
      list.push(card("material load", VS.num(f.mass_factor, 2) + " ×", f.mass_factor_sigma === null ? "" : "± " + VS.num(f.mass_factor_sigma, 2)),
        card("exciting force", VS.num(f.force_scale, 2) + " ×", "running " + VS.num(f.frequency_hz, 3) + " Hz"),
        card("fault evidence", VS.num(f.evidence, 1), "Δχ²; baseline " + f.baseline),
        card("last window", VS.utc(f.time), f.commissioning || ""));
    }
    $("cards").replaceChildren(...list);
  }

  function signals(sig) {
    charts.lin.setData([sig.t, sig.x, sig.y, sig.z]);
    charts.rot.setData([sig.t, sig.theta_x, sig.theta_y, sig.theta_z]);
  }

  function ring(ctx, pts, sx, sy, color, dash, dpr) {
    ctx.beginPath();
    ctx.setLineDash(dash);
    ctx.strokeStyle = color;
    ctx.lineWidth = 2 * dpr;
    pts[0].forEach((x, i) => (i ? ctx.lineTo(sx(x), sy(pts[1][i])) : ctx.moveTo(sx(x), sy(pts[1][i]))));
    ctx.stroke();
  }

  function ellipse(ch, e) {
    const cv = $("ellipse-" + ch), dpr = window.devicePixelRatio || 1;
    const W = Math.round(cv.clientWidth * dpr) || 320, H = Math.round(cv.clientHeight * dpr) || 320;
    if (cv.width !== W || cv.height !== H) { cv.width = W; cv.height = H; }
    const ctx = cv.getContext("2d"), cap = $("cap-" + ch), name = ch.replace("theta_", "θ") + "–θz";
    ctx.clearRect(0, 0, W, H);
    if (!e) { cap.textContent = name + ": no window yet"; return; }
    // each axis scaled to its own range (θz moves far more than θx or θy): lines stay lines, slopes keep their sign
    const peak = (a) => 1.15 * Math.max(1e-12, ...a.map(Math.abs));
    const rx = peak([...e.now[0], ...e.healthy[0]]), ry = peak([...e.now[1], ...e.healthy[1]]);
    const m = 14 * dpr, sx = (x) => W / 2 + (x / rx) * (W / 2 - m), sy = (y) => H / 2 - (y / ry) * (H / 2 - m);
    ctx.setLineDash([]); ctx.strokeStyle = "#d9dee5"; ctx.lineWidth = dpr;
    ctx.beginPath(); ctx.moveTo(0, H / 2); ctx.lineTo(W, H / 2); ctx.moveTo(W / 2, 0); ctx.lineTo(W / 2, H); ctx.stroke();
    ring(ctx, e.healthy, sx, sy, "#1e7b34", [6 * dpr, 4 * dpr], dpr);
    ring(ctx, e.now, sx, sy, "#d2521b", [], dpr);
    if (e.slope !== null) {
      ctx.setLineDash([]); ctx.strokeStyle = "#1d232b"; ctx.lineWidth = dpr;
      ctx.beginPath(); ctx.moveTo(sx(-rx), sy(-rx * e.slope)); ctx.lineTo(sx(rx), sy(rx * e.slope)); ctx.stroke();
    }
    ctx.fillStyle = "#5f6b7a"; ctx.font = 12 * dpr + "px sans-serif";
    ctx.fillText(name.split("–")[0] + " ±" + ry.toFixed(1) + " µrad", 6 * dpr, 16 * dpr);
    ctx.fillText("θz ±" + rx.toFixed(1) + " µrad", W - 110 * dpr, H - 8 * dpr);
    cap.textContent = name + ": long-axis slope " + (e.slope === null ? "–" : (e.slope >= 0 ? "+" : "") + e.slope.toFixed(4))
      + " · red: last window · green dashed: healthy model · black: the slope · axes scaled apart";
  }

  function alerts(list) {
    $("no-alerts").hidden = list.length > 0;
    $("alerts").replaceChildren(...list.map((a) => {
      const tr = VS.el("tr", null, a.active ? "level-" + a.level : "");
      tr.append(VS.el("td", VS.utc(a.time)), VS.el("td", a.kind), VS.el("td", a.active ? a.level : "clear"), VS.el("td", a.message));
      return tr;
    }));
  }

  let connected = false;
  function render(d) {
    span = d.span_s; thresholds = d.thresholds;
    addTrend(d.trend, d.append);
    cards(d.row, d.features);
    signals(d.signals);
    ellipse("theta_x", d.ellipses.theta_x);
    ellipse("theta_y", d.ellipses.theta_y);
    alerts(d.alerts);
    $("status").textContent = "last data " + VS.utc(d.row.last_data) + (d.row.age_s !== null ? " (" + VS.age(d.row.age_s) + ")" : "")
      + (connected ? " · connected" : " · reconnecting…");
  }

  makeCharts();
  window.addEventListener("resize", () => {
    for (const [k, el] of [["trend", "trend"], ["lin", "signals-lin"], ["rot", "signals-rot"]])
      charts[k].setSize({ width: width($(el)), height: charts[k].height });
  });
  const src = VS.stream("/events/screen/" + encodeURIComponent(id), render, (ok, closed) => {
    connected = ok;
    if (closed) $("status").textContent = "no such screen, or the monitor stopped";
  });
  src.addEventListener("gone", () => { src.close(); $("status").textContent = "this screen is no longer monitored"; });
})();
