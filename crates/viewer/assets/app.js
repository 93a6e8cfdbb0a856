// endonav viewer page: one plain ES module, no dependencies.
//
// The server streams states (frames) of one episode at a time; this page draws the newest
// on top of the case's pre-rendered lumen picture (AP and lateral panels), interpolating
// device shapes between two states so that motion looks continuous at the display's frame
// rate (the simulation itself advances at the control rate, 7.5 states/s at real time).
// `window.endonav` exposes the page state and frame counters to tests and benchmarks.

const $ = (id) => document.getElementById(id);
const CATH = 'rgb(240,130,20)';
const WIRE = 'rgb(15,15,20)';
const TARGET = 'rgb(26,158,51)';
const DISTAL_MM = 15; // guidewire length coloured by the tip force, from the tip

const KEYMAP = {
  ArrowUp: 'wire_push', ArrowDown: 'wire_pull', ArrowRight: 'wire_rotate_pos', ArrowLeft: 'wire_rotate_neg',
  w: 'cath_push', s: 'cath_pull', d: 'cath_rotate_pos', a: 'cath_rotate_neg',
};

const S = {
  ws: null, welcome: null, scene: null, img: null, imgReady: false,
  mode: 'watch', running: false, paused: false, episode: null, outcome: null,
  frames: [],          // scalars of every state of the episode (t = 0 first)
  cur: null, prev: null, curAt: 0, stepMs: 133,
  replay: null,        // {frames, idx, playing, speed, acc, last, msg}
  held: new Set(),
  stats: { draws: 0, framesRx: 0, statesRx: 0, messages: 0, errors: [], since: performance.now() },
  lastDrawKey: '', chartDirty: true,
  recorded: [], notes: [],
};

// ---------------------------------------------------------------- connection

function connect() {
  const ws = new WebSocket(`ws://${location.host}/ws`);
  S.ws = ws;
  ws.onopen = () => { setConn('connected', 'ok'); };
  ws.onclose = () => { setConn('disconnected', 'bad'); S.running = false; };
  ws.onerror = () => { setConn('error', 'bad'); };
  ws.onmessage = (ev) => {
    S.stats.messages++;
    let m;
    try { m = JSON.parse(ev.data); } catch (e) { log(`bad message from server: ${e}`, 'err'); return; }
    handle(m);
  };
}

function send(obj) {
  if (S.ws && S.ws.readyState === WebSocket.OPEN) S.ws.send(JSON.stringify(obj));
}

function setConn(text, cls) { const c = $('conn'); c.textContent = text; c.className = `conn ${cls}`; }

function log(text, cls = 'info') {
  const d = document.createElement('div');
  d.className = cls; d.textContent = text;
  const l = $('log'); l.prepend(d);
  while (l.childNodes.length > 40) l.removeChild(l.lastChild);
}

// ---------------------------------------------------------------- messages

function handle(m) {
  switch (m.type) {
    case 'welcome': onWelcome(m); break;
    case 'listing': onListing(m); break;
    case 'scene': onScene(m); break;
    case 'episode': onEpisode(m); break;
    case 'frames': onFrames(m.frames); break;
    case 'end': onEnd(m); break;
    case 'replay': onReplay(m); break;
    case 'status': S.paused = m.paused; updatePause(); break;
    case 'error':
      S.stats.errors.push(m);
      log(`${m.code}: ${m.message}`, 'err');
      break;
    default: log(`unknown message ${m.type}`, 'err');
  }
}

function onWelcome(m) {
  S.welcome = m;
  const cs = $('case');
  cs.innerHTML = '';
  for (const c of m.cases) {
    const o = document.createElement('option');
    o.value = c.index; o.textContent = c.key === c.source ? c.key : `${c.key} (${c.source})`;
    cs.appendChild(o);
  }
  cs.value = m.initial_case;
  const ts = $('target');
  for (let i = 0; i < 10; i++) {
    const o = document.createElement('option'); o.value = i; o.textContent = `${i}`; ts.appendChild(o);
  }
  const ctl = $('controller');
  ctl.innerHTML = '';
  for (const c of m.controllers) {
    const o = document.createElement('option'); o.value = c;
    o.textContent = m.baselines.includes(c) ? `${c} (baseline)` : c; ctl.appendChild(o);
  }
  const lg = $('legend');
  lg.innerHTML = '';
  for (const k of m.keys) {
    const tr = document.createElement('tr'); tr.dataset.key = k.key;
    tr.innerHTML = `<td>${k.label}</td><td>${k.action}</td>`;
    lg.appendChild(tr);
  }
  const extra = document.createElement('tr');
  extra.innerHTML = '<td>␣</td><td>pause / resume</td>';
  lg.appendChild(extra);
  const extra2 = document.createElement('tr');
  extra2.innerHTML = '<td>R</td><td>new episode</td>';
  lg.appendChild(extra2);
  $('ramp').textContent = m.ramp_s;
  $('task').textContent = m.task_toml;
  $('fmax').textContent = (m.force_threshold_n * 1000).toFixed(0);
  S.stepMs = m.dt_s * 1000;
}

function onListing(m) {
  const f = $('replay-file');
  const keep = f.value;
  f.innerHTML = '';
  const add = (e, kind) => {
    const o = document.createElement('option');
    o.value = JSON.stringify({ root: e.root, path: e.path });
    o.textContent = `${kind}: ${e.root === 'record' ? 'recorded/' : ''}${e.path} (${e.episodes})`;
    f.appendChild(o);
  };
  for (const e of m.demonstrations) add(e, 'demos');
  for (const e of m.episode_files) add(e, 'episodes');
  if ([...f.options].some((o) => o.value === keep)) f.value = keep;
  const ctl = $('controller');
  const cp = $('replay-checkpoint');
  for (const sel of [ctl, cp]) for (const o of [...sel.options]) if (o.dataset.checkpoint) o.remove();
  for (const e of m.checkpoints) {
    const o = document.createElement('option');
    o.value = `policy:${e.path}`; o.dataset.checkpoint = e.path; o.textContent = `policy: ${e.path}`;
    ctl.appendChild(o);
    const o2 = o.cloneNode(true); o2.value = e.path; cp.appendChild(o2);
  }
}

function onScene(m) {
  S.scene = m;
  S.imgReady = false;
  const img = new Image();
  img.onload = () => { S.imgReady = true; S.lastDrawKey = ''; };
  img.onerror = () => log(`cannot load the picture of ${m.key}`, 'err');
  img.src = m.image;
  S.img = img;
  const c = $('scene');
  c.width = m.width_px; c.height = m.height_px;
  $('title').textContent = `${m.key}`;
}

function onEpisode(m) {
  S.episode = m; S.outcome = null; S.frames = []; S.cur = null; S.prev = null;
  S.running = true; S.paused = m.paused; S.replay = null; S.chartDirty = true;
  $('r-outcome').textContent = ''; $('r-outcome').className = 'outcome';
  $('title').textContent = `${m.case_key} · ${m.spec.side} target ${m.spec.target_index} · episode ${m.episode} · ${m.controller}`;
  updatePause();
}

function onFrames(frames) {
  S.stats.framesRx++;
  for (const f of frames) {
    S.stats.statesRx++;
    S.frames.push(f);
    if (f.guidewire_mm) {
      S.prev = S.cur;
      S.cur = f;
      S.curAt = performance.now();
    }
  }
  S.chartDirty = true;
  readout(frames[frames.length - 1]);
}

function onEnd(m) {
  S.running = false;
  S.outcome = m.outcome;
  const o = $('r-outcome');
  o.textContent = m.outcome.reason + (m.outcome.metrics && m.outcome.success ? ` in ${m.outcome.metrics.procedure_time_s.toFixed(1)} s` : '');
  o.className = `outcome ${m.outcome.success ? 'success' : 'failure'}`;
  if (m.recorded) { S.recorded.push(m.recorded); log(`recorded ${m.recorded}`); send({ type: 'list' }); }
  if (m.note) { S.notes.push(m.note); log(m.note); }
}

function onReplay(m) {
  S.running = false; S.episode = null;
  S.replay = { msg: m, frames: m.frames, idx: 0, playing: true, speed: Number($('rp-speed').value), acc: 0, last: performance.now() };
  S.frames = m.frames; S.chartDirty = true; S.outcome = m.outcome;
  const sc = $('scrub'); sc.max = m.frames.length - 1; sc.value = 0;
  $('title').textContent = `replay · ${m.path} #${m.episode} of ${m.episodes} · ${m.controller}`;
  const o = $('r-outcome');
  o.textContent = m.outcome.reason; o.className = `outcome ${m.outcome.success ? 'success' : 'failure'}`;
  log(m.note);
  setReplayIdx(0);
}

// ---------------------------------------------------------------- controls

function pick() {
  const p = { case: Number($('case').value), episode: Number($('episode').value) || 0, seed: Number($('seed').value) || 0 };
  if ($('side').value) p.side = $('side').value;
  if ($('target').value !== '') p.target = Number($('target').value);
  return p;
}

function speedValue(v) { return v === 'max' ? null : Number(v); }

function startWatch() {
  const c = $('controller').value;
  const msg = { type: 'watch', pick: pick(), controller: c, speed: speedValue($('speed').value) };
  if (c.startsWith('policy:')) { msg.controller = 'policy'; msg.checkpoint = c.slice(7); }
  send(msg);
  blurControls();
}

function startTeleop() {
  send({ type: 'teleop', pick: pick(), record: $('record').checked, keep_failures: $('keep-failures').checked });
  S.held.clear();
  blurControls();
}

function loadReplay() {
  const v = $('replay-file').value;
  if (!v) { log('no recording found in the runs or record folder', 'err'); return; }
  const f = JSON.parse(v);
  const msg = { type: 'replay', root: f.root, path: f.path, episode: Number($('replay-episode').value) || 0 };
  if ($('replay-checkpoint').value) msg.checkpoint = $('replay-checkpoint').value;
  send(msg);
}

function blurControls() { if (document.activeElement && document.activeElement.blur) document.activeElement.blur(); }

function setMode(mode) {
  S.mode = mode;
  for (const t of document.querySelectorAll('.tab')) t.classList.toggle('active', t.dataset.mode === mode);
  $('watch-box').classList.toggle('hidden', mode !== 'watch');
  $('teleop-box').classList.toggle('hidden', mode !== 'teleop');
  $('replay-box').classList.toggle('hidden', mode !== 'replay');
  if (mode === 'replay') send({ type: 'list' });
  blurControls(); // so that space and the arrow keys reach the page, not the tab button
}

function togglePause() {
  if (S.replay) { S.replay.playing = !S.replay.playing; S.replay.last = performance.now(); updatePause(); return; }
  send({ type: 'pause', paused: !S.paused });
}

function updatePause() {
  const playing = S.replay ? S.replay.playing : !S.paused;
  $('pause').textContent = playing ? 'Pause (space)' : 'Resume (space)';
  $('rp-play').textContent = S.replay && S.replay.playing ? 'pause' : 'play';
}

function newEpisode() {
  // R: the next episode of the schedule, in the current mode.
  if (S.episode) $('episode').value = S.episode.episode + 1;
  if (S.mode === 'teleop') startTeleop(); else if (S.mode === 'watch') startWatch();
}

function sendKeys() {
  send({ type: 'keys', held: [...S.held] });
  for (const tr of document.querySelectorAll('#legend tr')) tr.classList.toggle('on', S.held.has(tr.dataset.key));
}

function onKey(e, down) {
  const tag = e.target && e.target.tagName;
  if (tag === 'INPUT' && e.target.type !== 'checkbox' && e.target.type !== 'range') return;
  const k = e.key.length === 1 ? e.key.toLowerCase() : e.key;
  if (down && !e.repeat) {
    if (k === ' ') { e.preventDefault(); togglePause(); return; }
    if (k === 'r') { e.preventDefault(); newEpisode(); return; }
    if (S.replay && k === ',') { setReplayIdx(S.replay.idx - 1); return; }
    if (S.replay && k === '.') { setReplayIdx(S.replay.idx + 1); return; }
  }
  const name = KEYMAP[k];
  if (!name) return;
  e.preventDefault();
  if (S.mode !== 'teleop') return;
  const had = S.held.has(name);
  if (down) S.held.add(name); else S.held.delete(name);
  if (had !== S.held.has(name)) sendKeys();
}

function setReplayIdx(i) {
  const r = S.replay; if (!r) return;
  r.idx = Math.max(0, Math.min(r.frames.length - 1, i));
  r.acc = 0;
  $('scrub').value = r.idx;
  S.chartDirty = true;
  readout(r.frames[r.idx]);
}

// ---------------------------------------------------------------- drawing

function forceColour(fN) {
  const top = S.welcome ? S.welcome.force_threshold_n : 0.85;
  const t = Math.max(0, Math.min(1, fN / top));
  const g = [0.10, 0.62, 0.20], y = [0.95, 0.80, 0.10], r = [0.85, 0.10, 0.10];
  const lerp = (a, b, u) => a.map((v, i) => v + (b[i] - v) * u);
  const c = t < 0.5 ? lerp(g, y, t * 2) : lerp(y, r, (t - 0.5) * 2);
  return `rgb(${Math.round(c[0] * 255)},${Math.round(c[1] * 255)},${Math.round(c[2] * 255)})`;
}

function toPx(p, q) { // q: [x,y,z] mm → canvas px in panel p
  const cx = p.rect_px[0] + 0.5 * p.rect_px[2], cy = p.rect_px[1] + 0.5 * p.rect_px[3];
  const u = q[0] * p.right[0] + q[1] * p.right[1] + q[2] * p.right[2];
  const v = q[0] * p.up[0] + q[1] * p.up[1] + q[2] * p.up[2];
  return [cx + (u - p.center_mm[0]) * p.px_per_mm, cy - (v - p.center_mm[1]) * p.px_per_mm];
}

function points(flat) {
  const pts = [];
  for (let i = 0; i + 2 < flat.length; i += 3) pts.push([flat[i], flat[i + 1], flat[i + 2]]);
  return pts;
}

// Resample a tip-first polyline at arc lengths 0, step, 2·step … (mm).
function arcSample(pts, step, n) {
  const out = [];
  if (pts.length === 0) return out;
  let seg = 0, acc = 0;
  for (let i = 0; i < n; i++) {
    const d = i * step;
    while (seg < pts.length - 1) {
      const a = pts[seg], b = pts[seg + 1];
      const l = Math.hypot(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
      if (acc + l >= d || seg === pts.length - 2) {
        const u = l > 0 ? Math.min(1, Math.max(0, (d - acc) / l)) : 0;
        out.push([a[0] + (b[0] - a[0]) * u, a[1] + (b[1] - a[1]) * u, a[2] + (b[2] - a[2]) * u]);
        break;
      }
      acc += l; seg++;
    }
    if (pts.length === 1) out.push(pts[0]);
  }
  return out;
}

function length(pts) {
  let l = 0;
  for (let i = 1; i < pts.length; i++) l += Math.hypot(pts[i][0] - pts[i - 1][0], pts[i][1] - pts[i - 1][1], pts[i][2] - pts[i - 1][2]);
  return l;
}

// Device shape between two states: both resampled from the tip, blended by u.
function blend(a, b, u) {
  if (!a || u >= 1) return b;
  const la = length(a), lb = length(b);
  const l = la + (lb - la) * u;
  const step = 1.0;
  const n = Math.max(2, Math.ceil(l / step) + 1);
  const sa = arcSample(a, step, n), sb = arcSample(b, step, n);
  return sb.map((q, i) => { const p = sa[i]; return [p[0] + (q[0] - p[0]) * u, p[1] + (q[1] - p[1]) * u, p[2] + (q[2] - p[2]) * u]; });
}

function stroke(ctx, panel, pts, colour, width) {
  if (pts.length < 2) return;
  ctx.beginPath();
  const p0 = toPx(panel, pts[0]); ctx.moveTo(p0[0], p0[1]);
  for (let i = 1; i < pts.length; i++) { const p = toPx(panel, pts[i]); ctx.lineTo(p[0], p[1]); }
  ctx.strokeStyle = colour; ctx.lineWidth = width; ctx.lineCap = 'round'; ctx.lineJoin = 'round';
  ctx.stroke();
}

// The state to draw now: {cath, wire, force, t, key}.
function currentState(now) {
  if (S.replay) {
    const r = S.replay;
    if (r.playing && r.frames.length > 1) {
      r.acc += (now - r.last) * r.speed / S.stepMs;
      while (r.acc >= 1 && r.idx < r.frames.length - 1) { r.acc -= 1; r.idx++; $('scrub').value = r.idx; S.chartDirty = true; readout(r.frames[r.idx]); }
      if (r.idx >= r.frames.length - 1) { r.playing = false; r.acc = 0; updatePause(); }
    }
    r.last = now;
    const f = r.frames[r.idx], g = r.frames[Math.min(r.idx + 1, r.frames.length - 1)];
    const u = r.playing ? Math.min(1, r.acc) : 0;
    const cath = blend(points(f.catheter_mm), points(g.catheter_mm), u);
    const wire = blend(points(f.guidewire_mm), points(g.guidewire_mm), u);
    return { cath, wire, force: f.tip_force_n, t: f.t, key: `r${r.idx}:${u.toFixed(3)}` };
  }
  if (!S.cur) return null;
  const interval = S.episode && S.episode.speed ? S.stepMs / S.episode.speed : 0;
  const u = interval > 0 && S.prev && !S.paused ? Math.min(1, (now - S.curAt) / interval) : 1;
  const cath = blend(S.prev && points(S.prev.catheter_mm), points(S.cur.catheter_mm), u);
  const wire = blend(S.prev && points(S.prev.guidewire_mm), points(S.cur.guidewire_mm), u);
  return { cath, wire, force: S.cur.tip_force_n, t: S.cur.t, key: `l${S.cur.t}:${u.toFixed(3)}` };
}

function draw(now) {
  requestAnimationFrame(draw);
  const c = $('scene');
  const ctx = c.getContext('2d');
  if (!S.scene || !S.imgReady) return;
  const st = currentState(now);
  const key = `${S.scene.case}|${st ? st.key : '-'}|${S.frames.length}`;
  if (key === S.lastDrawKey) { drawChart(); return; }
  S.lastDrawKey = key;
  S.stats.draws++;
  ctx.drawImage(S.img, 0, 0, c.width, c.height);
  const target = S.replay ? S.replay.msg.target_mm : S.episode && S.episode.target_mm;
  const upto = S.replay ? S.replay.idx + 1 : S.frames.length;
  const radius = S.welcome ? S.welcome.success_radius_mm : 5;
  for (const p of S.scene.panels) {
    ctx.save();
    ctx.beginPath(); ctx.rect(p.rect_px[0], p.rect_px[1], p.rect_px[2], p.rect_px[3]); ctx.clip();
    if (target) {
      const q = toPx(p, target);
      ctx.beginPath(); ctx.arc(q[0], q[1], Math.max(4, radius * p.px_per_mm), 0, 2 * Math.PI);
      ctx.strokeStyle = TARGET; ctx.lineWidth = 2; ctx.stroke();
      ctx.beginPath(); ctx.arc(q[0], q[1], 3, 0, 2 * Math.PI); ctx.fillStyle = TARGET; ctx.fill();
    }
    // The tip's path, coloured by tip force.
    for (let i = 1; i < upto && i < S.frames.length; i++) {
      const a = toPx(p, S.frames[i - 1].tip_mm), b = toPx(p, S.frames[i].tip_mm);
      ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]);
      ctx.strokeStyle = forceColour(S.frames[i].tip_force_n); ctx.lineWidth = 1.5; ctx.stroke();
    }
    if (st) {
      const cw = Math.min(9, Math.max(3, 0.57 * p.px_per_mm));
      const ww = Math.max(1.6, 0.45 * cw);
      stroke(ctx, p, st.cath, CATH, cw);
      stroke(ctx, p, st.wire, WIRE, ww);
      // Tip force as colour along the distal guidewire.
      const distal = [];
      let acc = 0;
      for (let i = 0; i < st.wire.length; i++) {
        if (i > 0) acc += Math.hypot(st.wire[i][0] - st.wire[i - 1][0], st.wire[i][1] - st.wire[i - 1][1], st.wire[i][2] - st.wire[i - 1][2]);
        distal.push(st.wire[i]);
        if (acc >= DISTAL_MM) break;
      }
      const fc = forceColour(st.force);
      stroke(ctx, p, distal, fc, ww + 1.2);
      if (st.wire.length) { const tp = toPx(p, st.wire[0]); ctx.beginPath(); ctx.arc(tp[0], tp[1], ww + 2, 0, 2 * Math.PI); ctx.fillStyle = fc; ctx.fill(); }
    }
    ctx.restore();
    ctx.font = '600 16px system-ui, sans-serif'; ctx.fillStyle = '#333';
    ctx.fillText(p.name, p.rect_px[0] + 8, p.rect_px[1] + 20);
    if (st) { ctx.font = '14px system-ui, sans-serif'; ctx.fillText(`tip force ${(st.force * 1000).toFixed(1)} mN`, p.rect_px[0] + 8, p.rect_px[1] + 40); }
  }
  drawChart();
}

function drawChart() {
  if (!S.chartDirty) return;
  S.chartDirty = false;
  const c = $('chart'), ctx = c.getContext('2d');
  const W = c.width, H = c.height, L = 60, R = 60, T = 14, B = 26;
  ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, W, H);
  const fr = S.frames;
  const maxT = Math.max(S.welcome ? S.welcome.max_steps : 200, fr.length ? fr[fr.length - 1].t : 0);
  const x = (t) => L + (W - L - R) * t / maxT;
  const fMax = Math.max(S.welcome ? S.welcome.force_threshold_n * 1000 : 850, ...fr.map((f) => f.tip_force_n * 1000)) * 1.05;
  const pMax = Math.max(10, ...fr.map((f) => f.path_length_mm)) * 1.05;
  const yF = (v) => H - B - (H - T - B) * v / fMax;
  const yP = (v) => H - B - (H - T - B) * v / pMax;
  ctx.strokeStyle = '#ccc'; ctx.lineWidth = 1; ctx.beginPath();
  ctx.moveTo(L, T); ctx.lineTo(L, H - B); ctx.lineTo(W - R, H - B); ctx.lineTo(W - R, T); ctx.stroke();
  ctx.font = '12px system-ui, sans-serif'; ctx.fillStyle = '#a02323';
  ctx.fillText('tip force, mN', 4, T + 2); ctx.fillText(fMax.toFixed(0), 4, T + 16); ctx.fillText('0', 4, H - B);
  ctx.fillStyle = '#2d5fa8';
  ctx.fillText('path to go, mm', W - R - 86, T + 2); ctx.fillText(pMax.toFixed(0), W - R + 6, T + 16); ctx.fillText('0', W - R + 6, H - B);
  ctx.fillStyle = '#444'; ctx.fillText('step', W / 2, H - 6);
  for (let t = 0; t <= maxT; t += 50) ctx.fillText(`${t}`, x(t) - 6, H - B + 14);
  const line = (val, y, colour) => {
    if (fr.length < 1) return;
    ctx.beginPath(); ctx.moveTo(x(fr[0].t), y(val(fr[0])));
    for (const f of fr) ctx.lineTo(x(f.t), y(val(f)));
    ctx.strokeStyle = colour; ctx.lineWidth = 1.6; ctx.stroke();
  };
  if (S.welcome) { ctx.setLineDash([4, 4]); ctx.strokeStyle = '#e0a0a0'; ctx.beginPath(); const y = yF(S.welcome.force_threshold_n * 1000); ctx.moveTo(L, y); ctx.lineTo(W - R, y); ctx.stroke(); ctx.setLineDash([]); }
  line((f) => f.tip_force_n * 1000, yF, '#a02323');
  line((f) => f.path_length_mm, yP, '#2d5fa8');
  if (S.replay) { const t = S.replay.frames[S.replay.idx].t; ctx.strokeStyle = '#333'; ctx.beginPath(); ctx.moveTo(x(t), T); ctx.lineTo(x(t), H - B); ctx.stroke(); }
}

function readout(f) {
  if (!f) return;
  $('r-step').textContent = f.t;
  $('r-time').textContent = f.time_s.toFixed(2);
  $('r-force').textContent = (f.tip_force_n * 1000).toFixed(1);
  $('r-path').textContent = f.path_length_mm.toFixed(1);
  $('r-reward').textContent = f.reward == null ? '–' : f.reward.toFixed(4);
  $('r-return').textContent = f.episode_return.toFixed(3);
  $('r-ins').textContent = f.inserted_mm ? `${f.inserted_mm[0].toFixed(1)} / ${f.inserted_mm[1].toFixed(1)}` : '–';
}

// ---------------------------------------------------------------- wiring

function init() {
  for (const t of document.querySelectorAll('.tab')) t.addEventListener('click', () => setMode(t.dataset.mode));
  $('watch-start').addEventListener('click', startWatch);
  $('teleop-start').addEventListener('click', startTeleop);
  $('replay-load').addEventListener('click', loadReplay);
  $('refresh').addEventListener('click', () => send({ type: 'list' }));
  $('pause').addEventListener('click', togglePause);
  $('rp-play').addEventListener('click', togglePause);
  $('step').addEventListener('click', () => { if (S.replay) setReplayIdx(S.replay.idx + 1); else send({ type: 'step' }); });
  $('stop').addEventListener('click', () => send({ type: 'stop' }));
  $('rp-back').addEventListener('click', () => setReplayIdx(S.replay ? S.replay.idx - 1 : 0));
  $('rp-fwd').addEventListener('click', () => setReplayIdx(S.replay ? S.replay.idx + 1 : 0));
  $('rp-speed').addEventListener('change', () => { if (S.replay) S.replay.speed = Number($('rp-speed').value); });
  $('scrub').addEventListener('input', () => { if (S.replay) { S.replay.playing = false; updatePause(); setReplayIdx(Number($('scrub').value)); } });
  $('speed').addEventListener('change', () => { if (S.mode === 'watch') send({ type: 'speed', factor: speedValue($('speed').value) }); if (S.episode) S.episode.speed = speedValue($('speed').value); });
  $('case').addEventListener('change', () => { $('episode').value = 0; });
  window.addEventListener('keydown', (e) => onKey(e, true));
  window.addEventListener('keyup', (e) => onKey(e, false));
  window.addEventListener('blur', () => { if (S.held.size) { S.held.clear(); sendKeys(); } });
  connect();
  requestAnimationFrame(draw);
}

// Test and benchmark hooks (read-only views of the page state).
window.endonav = {
  state: () => ({
    connected: !!S.ws && S.ws.readyState === WebSocket.OPEN,
    mode: S.mode, running: S.running, paused: S.paused,
    scene: S.scene && { case: S.scene.case, key: S.scene.key, panels: S.scene.panels, loaded: S.imgReady },
    episode: S.episode, outcome: S.outcome, frames: S.frames.length,
    last: S.frames.length ? S.frames[S.frames.length - 1] : null,
    replay: S.replay && { idx: S.replay.idx, n: S.replay.frames.length, playing: S.replay.playing, shapes: S.replay.msg.shapes, note: S.replay.msg.note },
    recorded: S.recorded.slice(), notes: S.notes.slice(), errors: S.stats.errors.slice(),
    held: [...S.held],
  }),
  scene: () => S.scene,
  stats: () => ({ ...S.stats, errors: S.stats.errors.length, elapsed_ms: performance.now() - S.stats.since }),
  resetStats: () => { S.stats.draws = 0; S.stats.framesRx = 0; S.stats.statesRx = 0; S.stats.messages = 0; S.stats.since = performance.now(); },
};

init();
