// pinswarm mission control: plain JS, no build step. Reads are open; writes send the bearer token.
(() => {
  'use strict';
  const $ = (id) => document.getElementById(id);
  const COLORS = ['#2563eb', '#ea8a0c', '#0f9f6e', '#d6336c', '#7c3aed', '#0e8fb0', '#5d9c0a', '#dc2626'];
  const color = (gid) => (gid < 0 ? '#9aa3af' : COLORS[gid % COLORS.length]);
  const S = {
    missions: [], id: null, info: null, state: null, metrics: null, es: null,
    since: 0, events: [], target: 'all', view: null, lastGoal: null, drawn: 0, stopArmed: false,
  };
  window.pinswarm = S; // for tests and the curious

  // ------------------------------------------------------------------ token
  const params = new URLSearchParams(location.search);
  if (params.get('token')) localStorage.setItem('pinswarm.token', params.get('token'));
  $('token').value = localStorage.getItem('pinswarm.token') || '';
  $('token').addEventListener('change', () => localStorage.setItem('pinswarm.token', $('token').value.trim()));

  // ------------------------------------------------------------------ API
  async function api(method, path, body) {
    const headers = {};
    if (body !== undefined) headers['content-type'] = 'application/json';
    const tok = $('token').value.trim();
    if (tok && method !== 'GET') headers.authorization = 'Bearer ' + tok;
    const r = await fetch('/api/v1' + path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
    let data = null;
    try { data = await r.json(); } catch (e) { data = null; }
    if (!r.ok) {
      const err = new Error((data && data.detail) || r.statusText);
      err.status = r.status;
      throw err;
    }
    return data;
  }

  let toastTimer = null;
  function toast(text, isError) {
    const t = $('toast');
    t.textContent = text;
    t.className = 'toast show' + (isError ? ' error' : '');
    clearTimeout(toastTimer);
    toastTimer = setTimeout(() => { t.className = 'toast'; }, 3500);
  }
  const fail = (e) => toast(e.status === 401 ? 'Needs a token: ' + e.message : e.message, true);

  // ------------------------------------------------------------------ missions
  async function refreshMissions() {
    try {
      const data = await api('GET', '/missions');
      S.missions = data.missions;
    } catch (e) { return; }
    const sel = $('mission-picker');
    const keep = S.id;
    sel.innerHTML = '';
    if (!S.missions.length) sel.append(new Option('no missions yet', ''));
    for (const m of S.missions.slice().reverse()) {
      sel.append(new Option(`${m.id} · ${m.scenario} · ${m.status}`, m.id));
    }
    if (keep) sel.value = keep;
    const me = S.missions.find((m) => m.id === S.id);
    if (me) {
      const first = !S.info;
      S.info = me;
      if (first) { layout(); draw(); }
      renderMission();
    }
    if (!S.id) {
      const pick = params.get('mission') || (S.missions.filter((m) => m.status === 'running').pop() || {}).id;
      if (pick && S.missions.find((m) => m.id === pick)) select(pick);
    }
  }

  async function refreshScenarios() {
    try {
      const data = await api('GET', '/scenarios');
      const sel = $('scenario-picker');
      sel.innerHTML = '';
      for (const s of data.scenarios) {
        const o = new Option(s.name, s.name);
        o.title = s.description;
        sel.append(o);
      }
    } catch (e) { /* the picker stays empty */ }
  }

  function select(id) {
    if (S.es) { S.es.close(); S.es = null; }
    S.id = id; S.state = null; S.metrics = null; S.events = []; S.since = 0; S.target = 'all';
    S.info = S.missions.find((m) => m.id === id) || null;
    $('mission-picker').value = id;
    history.replaceState(null, '', '?mission=' + encodeURIComponent(id));
    layout(); renderMission(); draw(); connect();
    pollEvents(); pollMetrics();
  }

  function connect() {
    if (!S.id) return;
    const id = S.id;
    const es = new EventSource(`/api/v1/missions/${encodeURIComponent(id)}/stream?rate=15`);
    S.es = es;
    es.addEventListener('state', (ev) => {
      if (S.id !== id) return;
      S.state = JSON.parse(ev.data);
      schedule();
    });
    es.addEventListener('end', () => { es.close(); if (S.es === es) S.es = null; refreshMissions(); });
    es.onerror = () => {
      es.close();
      if (S.es === es) S.es = null;
      // Not live (yet): fetch what there is, retry the stream while the mission may still run.
      api('GET', `/missions/${encodeURIComponent(id)}/state`).then((st) => { if (S.id === id) { S.state = st; schedule(); } }).catch(() => {});
      setTimeout(() => {
        const m = S.missions.find((x) => x.id === id);
        if (S.id === id && !S.es && m && (m.status === 'starting' || m.status === 'running')) connect();
      }, 1500);
    };
  }

  // ------------------------------------------------------------------ panels
  function renderMission() {
    const m = S.info;
    const st = S.state;
    $('hint').style.display = m ? 'none' : '';
    const status = m ? (m.paused && m.status === 'running' ? 'paused' : m.status) : '—';
    $('status').textContent = status;
    $('status').className = 'badge ' + status;
    $('m-scenario').textContent = m ? m.scenario : '—';
    $('m-tick').textContent = st ? `${st.tick} / ${m ? m.n_ticks : '?'}` : '—';
    $('m-time').textContent = st ? `${st.time.toFixed(2)} s` : '—';
    $('m-pace').textContent = m ? m.pace : '—';
    const live = m && (m.status === 'running' || m.status === 'starting');
    for (const b of ['pause', 'resume', 'step', 'stop']) $(b).disabled = !live;
    if (live) {
      $('pause').disabled = m.paused;
      $('resume').disabled = !m.paused;
      $('step').disabled = !m.paused;
    }
  }

  function renderGroups() {
    const st = S.state;
    const body = document.querySelector('#groups tbody');
    const groups = st ? st.groups : [];
    const sel = $('goal-target');
    const want = ['all', ...groups.map((g) => String(g.id))];
    const have = Array.from(sel.options).map((o) => o.value);
    if (want.join() !== have.join()) {
      sel.innerHTML = '';
      sel.append(new Option('the whole swarm', 'all'));
      for (const g of groups) sel.append(new Option(`group ${g.id} (${g.members.length} agents)`, String(g.id)));
    }
    if (!want.includes(S.target)) S.target = 'all';
    sel.value = S.target;
    body.innerHTML = '';
    for (const g of groups) {
      const tr = document.createElement('tr');
      if (String(g.id) === S.target) tr.className = 'selected';
      const status = g.claimed_by ? `<span class="claimed">held by ${esc(g.claimed_by)}</span>` : esc(g.status || '—');
      tr.innerHTML = `<td><span class="swatch" style="background:${color(g.id)}"></span></td><td>${g.id}${g.minimal ? ' <small>min.</small>' : ''}</td>` +
        `<td>${g.members.length}</td><td>${g.pin >= 0 ? g.pin : '—'}</td><td>${g.operator}</td><td>${status}</td>`;
      tr.addEventListener('click', () => { S.target = String(g.id); renderGroups(); draw(); });
      body.append(tr);
    }
  }

  const fmt = (v, unit) => (v === null || v === undefined ? '—' : `${v.toFixed(2)}${unit ? ' ' + unit : ''}`);
  function renderMetrics() {
    const k = S.metrics;
    $('k-groups').textContent = k ? k.group_count : '—';
    $('k-conn').textContent = k ? `${fmt(k.connectivity.max)} (limit ${k.connectivity.threshold})` : '—';
    $('k-track').textContent = k ? fmt(k.tracking_error, 'm') : '—';
    $('k-effort').textContent = k ? fmt(k.pin_effort, 'm/s²') : '—';
    $('k-rate').textContent = k ? `${k.tick_rate.toFixed(0)} ticks/s` : '—';
    const sf = k ? k.safety : null;
    const sep = $('k-sep');
    sep.textContent = sf ? `${fmt(sf.min_separation, 'm')} (d_safe ${sf.d_safe})` : '—';
    sep.style.color = sf && sf.agent_ticks_below_d_safe > 0 ? 'var(--danger)' : '';
    const clear = $('k-clear');
    clear.textContent = sf ? `${fmt(sf.min_clearance, 'm')}${sf.obstacle_penetrations ? ` · ${sf.obstacle_penetrations} inside` : ''}` : '—';
    clear.style.color = sf && sf.obstacle_penetrations > 0 ? 'var(--danger)' : '';
    const thr = k ? k.connectivity.threshold : 0.4;
    const full = Math.max(thr * 1.5, 0.6);
    const v = k && k.connectivity.max !== null ? k.connectivity.max : 0;
    const bar = $('k-conn-bar');
    bar.style.width = `${Math.min(100, (100 * v) / full)}%`;
    bar.style.background = v >= thr ? 'var(--danger)' : 'var(--ok)';
    $('k-conn-thr').style.left = `${(100 * thr) / full}%`;
  }

  function esc(s) { return String(s).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' })[c]); }
  const xy = (p) => `(${Number(p[0]).toFixed(1)}, ${Number(p[1]).toFixed(1)})`;
  function summary(e) {
    const d = e.data;
    switch (e.kind) {
      case 'goal': return `group ${d.group} → ${xy(d.goal)}`;
      case 'plan': return `operator ${d.operator} planned ${(d.waypoints || []).length} waypoints for group ${d.group} (${d.status})`;
      case 'split': return `group ${d.group} split: ${d.members.length} + ${d.new_members.length} (new group ${d.new_group})`;
      case 'pin_change': return `group ${d.group}: pin ${d.old} → ${d.new} (${d.reason})`;
      case 'group_created': return `group ${d.group}: ${d.members.length} agents, pin ${d.pin}`;
      case 'claim': return `${d.claimant} took group ${d.group}`;
      case 'release': return `${d.claimant} released group ${d.group}`;
      default: return Object.keys(d).length ? esc(JSON.stringify(d)).slice(0, 80) : '';
    }
  }
  function renderEvents() {
    const ol = $('events');
    ol.innerHTML = '';
    for (const e of S.events.slice(-40).reverse()) {
      const li = document.createElement('li');
      const dt = S.info ? S.info.dt : 0.02;
      li.innerHTML = `<span class="t">${(e.tick * dt).toFixed(1)} s</span><span><span class="k">${esc(e.kind)}</span> ${summary(e)}</span>`;
      ol.append(li);
    }
  }

  async function pollEvents() {
    const id = S.id;
    if (!id) return;
    try {
      const page = await api('GET', `/missions/${encodeURIComponent(id)}/events?since=${S.since}&limit=500`);
      if (S.id !== id) return;
      S.events.push(...page.events);
      if (S.events.length > 200) S.events.splice(0, S.events.length - 200);
      S.since = page.next;
      if (page.events.length) renderEvents();
    } catch (e) { /* retried below */ }
  }
  async function pollMetrics() {
    const id = S.id;
    if (!id) return;
    try {
      const k = await api('GET', `/missions/${encodeURIComponent(id)}/metrics`);
      if (S.id === id) { S.metrics = k; renderMetrics(); }
    } catch (e) { /* not live */ }
  }

  // ------------------------------------------------------------------ canvas
  const canvas = $('map');
  const ctx = canvas.getContext('2d');
  const LEGEND_H = 34;

  function layout() {
    const dpr = window.devicePixelRatio || 1;
    const w = canvas.clientWidth;
    const h = canvas.clientHeight;
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
    if (!S.info) { S.view = null; return; }
    const b = S.info.map.bounds;
    const pad = 30;
    const s = Math.min((w - 2 * pad) / (b.xmax - b.xmin), (h - 2 * pad - LEGEND_H) / (b.ymax - b.ymin));
    const ox = (w - s * (b.xmax - b.xmin)) / 2;
    const oy = (h - LEGEND_H - s * (b.ymax - b.ymin)) / 2;
    S.view = { s, ox, oy, dpr, b, w, h };
  }
  const toScreen = (x, y) => { const v = S.view; return [v.ox + (x - v.b.xmin) * v.s, v.oy + (v.b.ymax - y) * v.s]; };
  const toWorld = (px, py) => { const v = S.view; return [v.b.xmin + (px - v.ox) / v.s, v.b.ymax - (py - v.oy) / v.s]; };
  S.toScreen = toScreen;
  S.toWorld = toWorld;

  let pending = false;
  function schedule() {
    if (pending) return;
    pending = true;
    requestAnimationFrame(() => { pending = false; draw(); renderMission(); renderGroups(); });
  }

  function alpha(hex, a) {
    const n = parseInt(hex.slice(1), 16);
    return `rgba(${(n >> 16) & 255},${(n >> 8) & 255},${n & 255},${a})`;
  }

  function draw() {
    const v = S.view;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    S.drawn = 0;
    if (!v) return;
    ctx.setTransform(v.dpr, 0, 0, v.dpr, 0, 0);
    const { b, s } = v;
    const map = S.info.map;
    const [x0, y0] = toScreen(b.xmin, b.ymax);
    const [x1, y1] = toScreen(b.xmax, b.ymin);
    // Map and grid (1 m, with 5 m labels).
    ctx.fillStyle = '#fbfcfd';
    ctx.fillRect(x0, y0, x1 - x0, y1 - y0);
    ctx.lineWidth = 1;
    for (let gx = Math.ceil(b.xmin); gx <= b.xmax; gx++) {
      const [px] = toScreen(gx, 0);
      ctx.strokeStyle = gx % 5 === 0 ? '#e2e6ec' : '#f0f2f5';
      ctx.beginPath(); ctx.moveTo(px, y0); ctx.lineTo(px, y1); ctx.stroke();
    }
    for (let gy = Math.ceil(b.ymin); gy <= b.ymax; gy++) {
      const [, py] = toScreen(0, gy);
      ctx.strokeStyle = gy % 5 === 0 ? '#e2e6ec' : '#f0f2f5';
      ctx.beginPath(); ctx.moveTo(x0, py); ctx.lineTo(x1, py); ctx.stroke();
    }
    ctx.fillStyle = '#9aa3af';
    ctx.font = '11px "DejaVu Sans", sans-serif';
    ctx.textAlign = 'center'; ctx.textBaseline = 'top';
    for (let gx = Math.ceil(b.xmin / 5) * 5; gx <= b.xmax; gx += 5) ctx.fillText(`${gx} m`, toScreen(gx, 0)[0], y1 + 4);
    ctx.textAlign = 'right'; ctx.textBaseline = 'middle';
    for (let gy = Math.ceil(b.ymin / 5) * 5; gy <= b.ymax; gy += 5) ctx.fillText(`${gy}`, x0 - 5, toScreen(0, gy)[1]);
    ctx.strokeStyle = '#c9cfd8';
    ctx.strokeRect(x0, y0, x1 - x0, y1 - y0);

    // Obstacles with their r' halo.
    const rp = map.r_prime * s;
    for (const c of map.circles) {
      const [cx, cy] = toScreen(c.center[0], c.center[1]);
      ctx.fillStyle = '#eef1f5';
      ctx.beginPath(); ctx.arc(cx, cy, c.radius * s + rp, 0, 2 * Math.PI); ctx.fill();
      ctx.fillStyle = '#cfd5de'; ctx.strokeStyle = '#a9b2bf'; ctx.lineWidth = 1.2;
      ctx.beginPath(); ctx.arc(cx, cy, c.radius * s, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
    }
    ctx.lineCap = 'round';
    for (const w of map.walls) {
      const [ax, ay] = toScreen(w.start[0], w.start[1]);
      const [bx, by] = toScreen(w.end[0], w.end[1]);
      ctx.strokeStyle = '#eef1f5'; ctx.lineWidth = 2 * rp;
      ctx.beginPath(); ctx.moveTo(ax, ay); ctx.lineTo(bx, by); ctx.stroke();
      ctx.strokeStyle = '#a9b2bf'; ctx.lineWidth = Math.max(3, 0.12 * s);
      ctx.beginPath(); ctx.moveTo(ax, ay); ctx.lineTo(bx, by); ctx.stroke();
    }
    ctx.lineCap = 'butt';

    const st = S.state;
    canvas.dataset.tick = st ? String(st.tick) : '';
    if (!st) { canvas.dataset.agents = '0'; return; }
    const agents = st.agents;
    const pos = agents.map((a) => toScreen(a.q[0], a.q[1]));

    // Paths, current waypoints and goals, under the agents.
    for (const g of st.groups) {
      const col = color(g.id);
      if (g.path.length > 1) {
        ctx.setLineDash([6, 5]); ctx.strokeStyle = alpha(col, 0.75); ctx.lineWidth = 2;
        ctx.beginPath();
        g.path.forEach((p, i) => { const [px, py] = toScreen(p[0], p[1]); if (i) ctx.lineTo(px, py); else ctx.moveTo(px, py); });
        ctx.stroke(); ctx.setLineDash([]);
      }
      if (g.waypoint) {
        const [wx, wy] = toScreen(g.waypoint[0], g.waypoint[1]);
        ctx.strokeStyle = col; ctx.lineWidth = 2; ctx.fillStyle = '#fff';
        ctx.beginPath(); ctx.arc(wx, wy, 5, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      }
      const [gx, gy] = toScreen(g.goal[0], g.goal[1]);
      ctx.strokeStyle = col; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.arc(gx, gy, 9, 0, 2 * Math.PI); ctx.stroke();
      ctx.fillStyle = col;
      ctx.beginPath(); ctx.arc(gx, gy, 3.5, 0, 2 * Math.PI); ctx.fill();
      ctx.beginPath(); ctx.moveTo(gx - 14, gy); ctx.lineTo(gx - 9, gy); ctx.moveTo(gx + 9, gy); ctx.lineTo(gx + 14, gy);
      ctx.moveTo(gx, gy - 14); ctx.lineTo(gx, gy - 9); ctx.moveTo(gx, gy + 9); ctx.lineTo(gx, gy + 14); ctx.stroke();
    }

    // Links.
    ctx.lineWidth = 1.4;
    for (const [i, j] of st.edges) {
      const gi = agents[i].group;
      ctx.strokeStyle = gi === agents[j].group && gi >= 0 ? alpha(color(gi), 0.45) : 'rgba(120,128,140,0.35)';
      ctx.beginPath(); ctx.moveTo(pos[i][0], pos[i][1]); ctx.lineTo(pos[j][0], pos[j][1]); ctx.stroke();
    }

    // The selected group's halo.
    const tgt = S.target === 'all' ? null : Number(S.target);
    const r = Math.max(4.5, 0.17 * s);
    if (tgt !== null) {
      ctx.fillStyle = alpha(color(tgt), 0.16);
      for (const a of agents) if (a.group === tgt) { ctx.beginPath(); ctx.arc(pos[a.id][0], pos[a.id][1], r * 2.3, 0, 2 * Math.PI); ctx.fill(); }
    }

    // Agents, pins on top.
    const order = agents.slice().sort((a, b2) => Number(a.pin) - Number(b2.pin));
    for (const a of order) {
      const [px, py] = pos[a.id];
      if (a.failed) {
        ctx.strokeStyle = '#9aa3af'; ctx.lineWidth = 2;
        ctx.beginPath(); ctx.moveTo(px - r, py - r); ctx.lineTo(px + r, py + r); ctx.moveTo(px + r, py - r); ctx.lineTo(px - r, py + r); ctx.stroke();
        continue;
      }
      ctx.fillStyle = color(a.group);
      ctx.beginPath(); ctx.arc(px, py, a.pin ? r * 1.35 : r, 0, 2 * Math.PI); ctx.fill();
      ctx.lineWidth = a.pin ? 2.5 : 1.5;
      ctx.strokeStyle = a.pin ? '#1f2430' : '#ffffff';
      ctx.stroke();
      S.drawn += 1;
    }

    // Group labels at the centroids.
    ctx.font = '600 12px "DejaVu Sans", sans-serif'; ctx.textAlign = 'left'; ctx.textBaseline = 'bottom';
    for (const g of st.groups) {
      if (!g.centroid) continue;
      const [cx, cy] = toScreen(g.centroid[0], g.centroid[1]);
      const label = `group ${g.id}${g.claimed_by ? ' · ' + g.claimed_by : ''}`;
      const tw = ctx.measureText(label).width;
      ctx.fillStyle = 'rgba(255,255,255,0.85)';
      ctx.fillRect(cx + 14, cy - 34, tw + 10, 18);
      ctx.fillStyle = color(g.id);
      ctx.fillText(label, cx + 19, cy - 18);
    }
    canvas.dataset.agents = String(S.drawn);
  }

  // ------------------------------------------------------------------ input
  canvas.addEventListener('mousemove', (ev) => {
    if (!S.view) return;
    const [x, y] = toWorld(ev.offsetX, ev.offsetY);
    $('cursor').textContent = `x ${x.toFixed(2)} m · y ${y.toFixed(2)} m`;
  });
  canvas.addEventListener('click', async (ev) => {
    if (!S.view || !S.state || !S.id) return;
    const px = ev.offsetX;
    const py = ev.offsetY;
    // An agent under the pointer selects its group.
    for (const a of S.state.agents) {
      const [ax, ay] = toScreen(a.q[0], a.q[1]);
      if (!a.failed && a.group >= 0 && Math.hypot(ax - px, ay - py) < 9) {
        S.target = String(a.group); renderGroups(); draw();
        toast(`Goal target: group ${a.group}`);
        return;
      }
    }
    const [x, y] = toWorld(px, py);
    const body = { x: Math.round(x * 100) / 100, y: Math.round(y * 100) / 100 };
    const path = S.target === 'all' ? `/missions/${encodeURIComponent(S.id)}/goal` : `/missions/${encodeURIComponent(S.id)}/groups/${S.target}/goal`;
    try {
      const r = await api('POST', path, body);
      S.lastGoal = r;
      toast(`Goal ${xy(r.goal)} for ${r.group === null ? 'the whole swarm' : 'group ' + r.group} from tick ${r.effective_tick}`);
    } catch (e) { fail(e); }
  });
  $('goal-target').addEventListener('change', (ev) => { S.target = ev.target.value; renderGroups(); draw(); });
  $('mission-picker').addEventListener('change', (ev) => { if (ev.target.value) select(ev.target.value); });

  async function control(command, body) {
    if (!S.id) return;
    try {
      const r = await api('POST', `/missions/${encodeURIComponent(S.id)}/${command}`, body);
      if (S.info) S.info.paused = r.paused;
      renderMission();
      refreshMissions();
    } catch (e) { fail(e); }
  }
  $('pause').addEventListener('click', () => control('pause'));
  $('resume').addEventListener('click', () => control('resume'));
  $('step').addEventListener('click', () => control('step', { ticks: 1 }));
  $('stop').addEventListener('click', async () => {
    if (!S.stopArmed) {
      S.stopArmed = true; $('stop').textContent = 'Confirm stop';
      setTimeout(() => { S.stopArmed = false; $('stop').textContent = 'Stop'; }, 3000);
      return;
    }
    S.stopArmed = false; $('stop').textContent = 'Stop';
    try { await api('DELETE', `/missions/${encodeURIComponent(S.id)}`); toast(`Mission ${S.id} stopped; its record is kept`); refreshMissions(); } catch (e) { fail(e); }
  });
  $('new-mission').addEventListener('submit', async (ev) => {
    ev.preventDefault();
    try {
      const m = await api('POST', '/missions', { scenario: $('scenario-picker').value, pace: $('pace-picker').value });
      toast(`Mission ${m.id} starting`);
      await refreshMissions();
      select(m.id);
    } catch (e) { fail(e); }
  });
  window.addEventListener('resize', () => { layout(); draw(); });

  // ------------------------------------------------------------------ start
  layout();
  refreshScenarios();
  refreshMissions();
  setInterval(refreshMissions, 3000);
  setInterval(pollEvents, 1500);
  setInterval(pollMetrics, 1000);
})();
