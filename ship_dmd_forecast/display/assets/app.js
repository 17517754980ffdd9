// Copyright 2026 ship_dmd_forecast contributors; SPDX-License-Identifier: Apache-2.0
// The bridge display page: reads /events (server-sent snapshots, docs/bridge_display.md) and
// draws them on canvases. No library and no other host: everything is here.
'use strict';

const COLOURS = { observed: '#1d2733', forecast: '#216fdb', band: 'rgba(33, 111, 219, 0.22)',
  grid: '#dde3ea', text: '#6b7785', now: '#c62828', go: '#1b8a3a', amber: '#d98c00',
  nogo: '#c62828' };
let updates = 0;

function byId(id) { return document.getElementById(id); }

function fmt(value, digits, unit) {
  if (value === null || value === undefined) return '\u2013';
  return value.toFixed(digits) + (unit ? '\u00a0' + unit : '');
}

function setText(id, text) {
  const el = byId(id);
  if (el.textContent !== text) el.textContent = text;
}

// A canvas sized to its CSS box at the device's pixel ratio; returns its 2D context.
function context(canvas) {
  const ratio = window.devicePixelRatio || 1;
  const width = canvas.clientWidth, height = canvas.clientHeight;
  if (canvas.width !== Math.round(width * ratio) || canvas.height !== Math.round(height * ratio)) {
    canvas.width = Math.round(width * ratio);
    canvas.height = Math.round(height * ratio);
  }
  const ctx = canvas.getContext('2d');
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  ctx.clearRect(0, 0, width, height);
  ctx.font = '11px system-ui, sans-serif';
  return { ctx, width, height };
}

// Round tick steps (1, 2, 5 x 10^k) covering [lo, hi] with about `count` ticks.
function ticks(lo, hi, count) {
  const raw = (hi - lo) / Math.max(count, 1);
  const power = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map((m) => m * power).find((s) => s >= raw) || raw;
  const out = [];
  for (let t = Math.ceil(lo / step) * step; t <= hi + step * 1e-9; t += step) out.push(t);
  return out;
}

// Axes of a plot: returns the data -> pixel maps.
function axes(ctx, box, xr, yr, xLabel, yUnit) {
  const left = 44, right = 6, top = 6, bottom = 18;
  const w = box.width - left - right, h = box.height - top - bottom;
  const X = (x) => left + (x - xr[0]) / (xr[1] - xr[0]) * w;
  const Y = (y) => top + (1 - (y - yr[0]) / (yr[1] - yr[0])) * h;
  ctx.strokeStyle = COLOURS.grid; ctx.fillStyle = COLOURS.text; ctx.lineWidth = 1;
  ctx.textAlign = 'right'; ctx.textBaseline = 'middle';
  for (const y of ticks(yr[0], yr[1], 4)) {
    ctx.beginPath(); ctx.moveTo(left, Y(y)); ctx.lineTo(left + w, Y(y)); ctx.stroke();
    ctx.fillText(+y.toPrecision(3) + '', left - 4, Y(y));
  }
  ctx.textAlign = 'center'; ctx.textBaseline = 'top';
  for (const x of ticks(xr[0], xr[1], Math.max(2, Math.floor(w / 60)))) {
    ctx.beginPath(); ctx.moveTo(X(x), top); ctx.lineTo(X(x), top + h); ctx.stroke();
    ctx.fillText(+x.toPrecision(3) + '', X(x), top + h + 3);
  }
  ctx.save(); ctx.translate(10, top + h / 2); ctx.rotate(-Math.PI / 2);
  ctx.textBaseline = 'middle'; ctx.fillText(yUnit, 0, 0); ctx.restore();
  ctx.textAlign = 'right'; ctx.fillText(xLabel, left + w, top + h + 3 - 12);
  return { X, Y, top, h };
}

function line(ctx, points, X, Y, colour, width) {
  ctx.strokeStyle = colour; ctx.lineWidth = width; ctx.beginPath();
  let started = false;
  for (const [t, x] of points) {
    if (t === null || x === null) { started = false; continue; }
    if (started) ctx.lineTo(X(t), Y(x)); else ctx.moveTo(X(t), Y(x));
    started = true;
  }
  ctx.stroke();
}

function shifted(points, now) { return (points || []).map(([t, x]) => [t - now, x]); }

function drawMotion(canvas, v, now) {
  const box = context(canvas), ctx = box.ctx;
  const observed = shifted(v.observed, now), forecast = shifted(v.forecast, now);
  const lower = shifted(v.lower, now), upper = shifted(v.upper, now);
  const all = observed.concat(forecast, lower, upper).filter(([t, x]) => t !== null && x !== null);
  if (!all.length) { ctx.fillStyle = COLOURS.text; ctx.fillText('no data yet', 50, 20); return; }
  const ts = all.map((p) => p[0]), xs = all.map((p) => p[1]);
  let lo = Math.min(...xs), hi = Math.max(...xs);
  const pad = Math.max((hi - lo) * 0.08, 1e-3); lo -= pad; hi += pad;
  const xr = [Math.min(...ts), Math.max(0, ...ts)];
  if (xr[1] - xr[0] < 1e-6) xr[1] = xr[0] + 1;
  const { X, Y, top, h } = axes(ctx, box, xr, [lo, hi], 't [s] from now', v.unit);
  if (lower.length && upper.length) {
    ctx.fillStyle = COLOURS.band; ctx.beginPath();
    lower.forEach(([t, x], i) => (i ? ctx.lineTo(X(t), Y(x)) : ctx.moveTo(X(t), Y(x))));
    for (let i = upper.length - 1; i >= 0; i--) ctx.lineTo(X(upper[i][0]), Y(upper[i][1]));
    ctx.closePath(); ctx.fill();
  }
  line(ctx, observed, X, Y, COLOURS.observed, 1.4);
  line(ctx, forecast, X, Y, COLOURS.forecast, 2);
  ctx.strokeStyle = COLOURS.now; ctx.setLineDash([4, 3]); ctx.beginPath();
  ctx.moveTo(X(0), top); ctx.lineTo(X(0), top + h); ctx.stroke(); ctx.setLineDash([]);
}

function drawTimeline(canvas, q) {
  const box = context(canvas), ctx = box.ctx;
  const within = q.p_within || [], dt = q.dt_s;
  if (!within.length || !dt) {
    ctx.fillStyle = COLOURS.text; ctx.fillText(q.message || 'no calm-window forecast', 50, 20);
    return;
  }
  // leads count from the answer's origin, age_s before now: the strip starts that far back
  const horizon = within.length * dt, confidence = q.confidence || 0.9, back = q.age_s || 0;
  const { X, Y, top, h } = axes(ctx, box, [-back, horizon - back], [0, 1], '', 'p');
  const complete = q.p_complete || [], nOp = within.length - complete.length + 1;
  within.forEach((p, k) => {
    // go: an operation started here completes with the confidence; amber: in limits here
    const startsWindow = k < complete.length && complete[k] !== null && complete[k] >= confidence;
    const inWindow = complete.some((c, s) => c >= confidence && s <= k && k < s + nOp);
    ctx.fillStyle = startsWindow || inWindow ? COLOURS.go
      : (p !== null && p >= confidence ? COLOURS.amber : COLOURS.nogo);
    const x0 = X(k * dt - back), x1 = X((k + 1) * dt - back);
    ctx.fillRect(x0, Y(p || 0), Math.max(1, x1 - x0), Y(0) - Y(p || 0));
  });
  ctx.strokeStyle = COLOURS.observed; ctx.setLineDash([4, 3]); ctx.beginPath();
  ctx.moveTo(X(-back), Y(confidence)); ctx.lineTo(X(horizon - back), Y(confidence));
  ctx.stroke();
  ctx.strokeStyle = COLOURS.now; ctx.beginPath();
  ctx.moveTo(X(0), top); ctx.lineTo(X(0), top + h); ctx.stroke(); ctx.setLineDash([]);
}

function plotFor(v) {
  let fig = byId('plot-' + v.name);
  if (!fig) {
    fig = document.createElement('figure');
    fig.className = 'plot'; fig.id = 'plot-' + v.name;
    fig.innerHTML = '<figcaption><span class="name"></span> <span class="value"></span>' +
      '</figcaption><canvas></canvas>';
    fig.querySelector('.name').textContent = v.name + ' [' + v.unit + ']';
    fig.querySelector('canvas').setAttribute('aria-label', v.description);
    byId('plots').appendChild(fig);
  }
  return fig;
}

function renderMotions(s) {
  const section = byId('motions'), stale = s.forecast_stale;
  section.classList.toggle('stale', stale);
  const age = fmt(s.forecast_age_s, 1, 's');
  setText('forecast-age', s.forecast_age_s === null ? 'no forecast yet'
    : (stale ? 'STALE forecast, age ' : 'forecast age ') + age +
      (s.stale_after_s === null ? '' : ' (stale after ' + fmt(s.stale_after_s, 0, 's') + ')'));
  for (const v of s.variables) {
    const fig = plotFor(v), last = v.observed.length ? v.observed[v.observed.length - 1][1] : null;
    const next = v.forecast ? v.forecast[v.forecast.length - 1] : null;
    const lead = next ? next[0] - s.now_stamp_s : null;
    fig.querySelector('.value').textContent = 'now ' + fmt(last, 2, v.unit) +
      (next ? ', forecast at ' + (lead >= 0 ? '+' : '') + fmt(lead, 0, 's') + ' ' +
        fmt(next[1], 2, v.unit) : '');
    if (s.now_stamp_s !== null) drawMotion(fig.querySelector('canvas'), v, s.now_stamp_s);
  }
}

function renderCalm(q) {
  // a stale answer never shows a light: it says how old it is instead
  const light = byId('light'), state = q.state, known = ['go', 'amber', 'no-go'].includes(state);
  const stale = q.stale && state !== 'absent';
  byId('calm').classList.toggle('stale', stale);
  light.className = 'light ' + (known && !stale ? state : 'unknown');
  setText('light', state === 'absent' ? 'no calm-window forecast'
    : (stale ? 'stale (' + state + ' ' + fmt(q.age_s, 0, 's') + ' ago)'
      : (known ? state : 'unavailable')));
  light.title = q.message || '';
  // the topic counts from its origin; the page counts from now
  const window = q.seconds_to_window, back = q.age_s || 0;
  setText('next-window', window === null || window === undefined ? 'none in the horizon'
    : (window - back >= 0 ? fmt(window - back, 1, 's') : 'now (began ' +
      fmt(back - window, 1, 's') + ' ago)'));
  setText('next-probability', fmt(q.p_next_window, 2));
  setText('p-window', fmt(q.p_window, 2));
  setText('t-op', fmt(q.t_op_s, 1, 's'));
  setText('confidence', fmt(q.confidence, 2));
  setText('limits', (q.limits || '\u2013').split(';').join('; '));
  setText('binding-limit', q.binding_limit || q.reason || '\u2013');
  drawTimeline(byId('timeline'), q);
}

function renderHealth(h) {
  const status = byId('health-status');
  status.className = 'status-' + h.status;
  setText('health-status', h.status + (h.message ? ': ' + h.message : ''));
  setText('health-te', fmt(h.encounter_period_s, 2, 's') +
    (h.encounter_period_estimate_s ? ' (estimate ' + fmt(h.encounter_period_estimate_s, 2, 's') + ')' : ''));
  const skill = (h.skill_nrmse || []).filter(([, x]) => x !== null);
  setText('health-skill', skill.length ? skill.map(([w, x]) => w + ' wave' + (w > 1 ? 's ' : ' ') +
    x.toFixed(2)).join(', ') : 'not scored yet');
  setText('health-age', fmt(h.forecast_age_s, 1, 's'));
  // the choice of the auto method is a long description: its start here, all of it on hover
  const choice = h.choice && h.choice.length > 48 ? h.choice.slice(0, 47) + '\u2026' : h.choice;
  setText('health-method', h.method ? h.method + (choice ? ' (' + choice + ')' : '') : '\u2013');
  byId('health-method').title = h.choice || '';
}

function render(s) {
  renderMotions(s);
  renderCalm(s.quiescence);
  renderHealth(s.health);
  setText('ship-time', s.now_stamp_s === null ? 'no input yet' : 'ship time ' + fmt(s.now_stamp_s, 1, 's'));
  updates += 1;
  document.body.dataset.updates = String(updates);
  if (updates === 1) document.body.dataset.firstRenderMs = performance.now().toFixed(1);
}

function connect() {
  const events = new EventSource('/events');
  const badge = byId('connection');
  events.onopen = () => { badge.textContent = 'live'; badge.className = 'connection live'; };
  events.onerror = () => { badge.textContent = 'reconnecting'; badge.className = 'connection'; };
  events.onmessage = (e) => render(JSON.parse(e.data));
}

connect();
