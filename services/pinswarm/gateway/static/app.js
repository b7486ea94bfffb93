// pinswarm mission control: plain JS, no build step, no library. Every string from the server or a
// mission is put in the page as text (textContent, new Option, canvas fillText), never parsed as HTML.
(() => {
  'use strict';
  const PS = window.PS;
  const $ = (id) => document.getElementById(id);
  const TRAIL_S = 5;
  const STALL_SHOW_S = 10;
  const S = {
    missions: [], id: null, info: null, state: null, metrics: null, stream: null,
    since: 0, events: [], target: 'all', lastGoal: null, stopArmed: false,
    hist: null, scrub: null, frame: null, trail: [], stalled: {}, noRoute: {},
    pendingGoal: null, starting: null, upload: null,
  };
  window.pinswarm = S; // for tests and the curious

  // ------------------------------------------------------------------ DOM helpers
  function el(tag, props, ...children) {
    const e = document.createElement(tag);
    if (props) {
      for (const [k, v] of Object.entries(props)) {
        if (k === 'class') e.className = v;
        else if (k === 'style') Object.assign(e.style, v);
        else e[k] = v;
      }
    }
    for (const c of children) if (c !== null && c !== undefined) e.append(c); // strings become text nodes
    return e;
  }

  // ------------------------------------------------------------------ token
  // The token comes as a URL fragment (#token=...), which browsers never send to a server, so it is in no
  // access log; it is moved to local storage and removed from the address bar at once.
  const params = new URLSearchParams(location.search);
  const frag = new URLSearchParams(location.hash.replace(/^#/, ''));
  if (frag.get('token')) localStorage.setItem('pinswarm.token', frag.get('token'));
  if (frag.get('token') || params.has('token')) {
    params.delete('token');
    const q = params.toString();
    history.replaceState(null, '', location.pathname + (q ? '?' + q : ''));
  }
  $('token').value = localStorage.getItem('pinswarm.token') || '';
  const saveToken = () => localStorage.setItem('pinswarm.token', $('token').value.trim());
  $('token').addEventListener('change', saveToken);
  $('token-form').addEventListener('submit', (ev) => { ev.preventDefault(); saveToken(); });
  const token = () => $('token').value.trim();

  // ------------------------------------------------------------------ API
  async function api(method, path, body) {
    const headers = {};
    if (body !== undefined) headers['content-type'] = 'application/json';
    if (token()) headers.authorization = 'Bearer ' + token();
    const r = await fetch('/api/v1' + path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
    let data = null;
    try { data = await r.json(); } catch (e) { data = null; }
    if (!r.ok) {
      const err = new Error((data && data.detail) || r.statusText || `HTTP ${r.status}`);
      err.status = r.status;
      throw err;
    }
    return data;
  }
  const mpath = (suffix) => `/missions/${encodeURIComponent(S.id)}${suffix || ''}`;

  let toastTimer = null;
  function toast(text, isError) {
    const t = $('toast');
    t.textContent = text;
    t.className = 'toast show' + (isError ? ' error' : '');
    t.dataset.kind = isError ? 'error' : 'info';
    clearTimeout(toastTimer);
    toastTimer = setTimeout(() => { t.className = 'toast'; }, isError ? 6000 : 3500);
  }
  const fail = (e) => toast(e.status === 401 ? 'Needs a token: ' + e.message : e.message, true);

  // ------------------------------------------------------------------ missions
  async function refreshMissions() {
    try {
      S.missions = (await api('GET', '/missions')).missions;
    } catch (e) { return; }
    const sel = $('mission-picker');
    const options = S.missions.length ? S.missions.slice().reverse().map((m) => new Option(`${m.id} · ${m.scenario} · ${m.status}`, m.id)) : [new Option('no missions yet', '')];
    sel.replaceChildren(...options);
    if (S.id) sel.value = S.id;
    const me = S.missions.find((m) => m.id === S.id);
    if (me) {
      const first = !S.info;
      S.info = me;
      if (first) { map.fit(me.map.bounds); draw(); }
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
      $('scenario-picker').replaceChildren(...data.scenarios.map((s) => Object.assign(new Option(s.name, s.name), { title: s.description })));
    } catch (e) { /* the picker stays empty */ }
  }

  function select(id) {
    if (S.stream) { S.stream.close(); S.stream = null; }
    Object.assign(S, { id, state: null, metrics: null, events: [], since: 0, target: 'all', hist: null, scrub: null, frame: null, trail: [], stalled: {}, noRoute: {}, pendingGoal: null });
    $('confirm').hidden = true;
    S.info = S.missions.find((m) => m.id === id) || null;
    $('mission-picker').value = id;
    history.replaceState(null, '', '?mission=' + encodeURIComponent(id));
    map.fit(S.info ? S.info.map.bounds : null);
    $('events').replaceChildren();
    renderMission(); renderScrub(); draw(); connect();
    pollEvents(); pollMetrics(); pollHistory();
    if (S.info && S.info.status === 'starting' && !(S.starting && S.starting.id === id)) {
      S.starting = { id };
      trackProgress(id);
    } else if (S.starting && S.starting.id !== id) {
      endProgress();
    }
  }

  function connect() {
    if (!S.id) return;
    const id = S.id;
    const stream = PS.openStream(`/api/v1/missions/${encodeURIComponent(id)}/stream?rate=15`, token(), {
      event(name, data) {
        if (S.id !== id) return;
        if (name === 'state') { onState(JSON.parse(data)); } else if (name === 'end') { refreshMissions(); }
      },
      closed() {
        if (S.stream === stream) S.stream = null;
        if (S.id !== id) return;
        // Not live (yet, or any more): show what there is; retry while the mission may still run.
        api('GET', `/missions/${encodeURIComponent(id)}/state`).then((st) => { if (S.id === id) onState(st); }).catch(() => {});
        setTimeout(() => {
          const m = S.missions.find((x) => x.id === id);
          if (S.id === id && !S.stream && m && (m.status === 'starting' || m.status === 'running')) connect();
        }, 1500);
      },
    });
    S.stream = stream;
  }

  function onState(st) {
    S.state = st;
    const dt = S.info ? S.info.dt : 0.02;
    const last = S.trail.length ? S.trail[S.trail.length - 1].tick : -Infinity;
    if (st.tick < last) S.trail = [];
    if (st.tick - last >= Math.max(1, Math.round(0.1 / dt))) S.trail.push({ tick: st.tick, q: st.agents.map((a) => a.q) });
    while (S.trail.length && (st.tick - S.trail[0].tick) * dt > TRAIL_S) S.trail.shift();
    schedule();
  }

  // ------------------------------------------------------------------ panels
  function renderMission() {
    const m = S.info;
    const st = S.state;
    const k = S.metrics;
    $('hint').style.display = m ? 'none' : '';
    const status = m ? (m.paused && m.status === 'running' ? 'paused' : m.status) : '—';
    $('status').textContent = status;
    $('status').className = 'badge ' + status;
    $('m-scenario').textContent = m ? m.scenario : '—';
    const tick = st ? st.tick : k ? k.tick : m && m.tick !== null ? m.tick : null;
    $('m-tick').textContent = tick !== null ? `${tick} / ${m ? m.n_ticks : '?'}` : '—';
    $('m-time').textContent = tick !== null && m ? `${(tick * m.dt).toFixed(2)} s of ${m.duration} s` : '—';
    $('m-pace').textContent = m ? m.pace : '—';
    const live = m && (m.status === 'running' || m.status === 'starting');
    for (const b of ['pause', 'resume', 'step', 'stop']) $(b).disabled = !live;
    if (live) {
      $('pause').disabled = m.paused;
      $('resume').disabled = !m.paused;
      $('step').disabled = !m.paused;
    }
  }

  function groupStatus(g) {
    const dt = S.info ? S.info.dt : 0.02;
    const now = S.state ? S.state.tick : 0;
    if (g.claimed_by) return { text: `held by ${g.claimed_by}`, cls: 'claimed' };
    if (g.status === 'no_path' || S.noRoute[g.id] !== undefined) return { text: 'no route', cls: 'warn' };
    const stuck = S.stalled[g.id];
    if (g.stalled || (stuck !== undefined && (now - stuck) * dt <= STALL_SHOW_S)) return { text: 'stalled, replanning', cls: 'warn' };
    return { text: g.status || '—', cls: g.status === 'arrived' ? 'ok' : '' };
  }

  function renderGroups() {
    const st = S.state;
    const groups = st ? st.groups : [];
    const sel = $('goal-target');
    const want = ['all', ...groups.map((g) => String(g.id))];
    if (want.join() !== Array.from(sel.options).map((o) => o.value).join()) {
      sel.replaceChildren(new Option('the whole swarm', 'all'), ...groups.map((g) => new Option(`group ${g.id} (${g.members.length} agents)`, String(g.id))));
    }
    if (!want.includes(S.target)) S.target = 'all';
    sel.value = S.target;
    const rows = groups.map((g) => {
      const gs = groupStatus(g);
      const tr = el('tr', { class: String(g.id) === S.target ? 'selected' : '' },
        el('td', null, el('span', { class: 'swatch', style: { background: PS.color(g.id) } })),
        el('td', null, String(g.id), g.minimal ? el('small', null, ' min.') : null),
        el('td', null, String(g.members.length)),
        el('td', null, g.pin >= 0 ? String(g.pin) : '—'),
        el('td', null, String(g.operator)),
        el('td', null, el('span', { class: 'gstatus ' + gs.cls }, gs.text)));
      tr.dataset.group = String(g.id);
      tr.addEventListener('click', () => { S.target = String(g.id); renderGroups(); draw(); });
      return tr;
    });
    document.querySelector('#groups tbody').replaceChildren(...rows);
  }

  const fmt = (v, unit, digits) => (v === null || v === undefined ? '—' : `${v.toFixed(digits === undefined ? 2 : digits)}${unit ? ' ' + unit : ''}`);
  function renderMetrics() {
    const k = S.metrics;
    $('k-groups').textContent = k ? String(k.group_count) : '—';
    $('k-conn').textContent = k ? `${fmt(k.connectivity.max)} (limit ${k.connectivity.threshold})` : '—';
    $('k-track').textContent = k ? fmt(k.tracking_error, 'm') : '—';
    $('k-effort').textContent = k ? fmt(k.pin_effort, 'm/s²') : '—';
    $('k-rate').textContent = k ? `${k.tick_rate.toFixed(0)} ticks/s` : '—';
    const sf = k ? k.safety : null;
    const sep = $('k-sep');
    sep.textContent = sf ? `${fmt(sf.min_separation, 'm', 3)} (d_safe ${sf.d_safe})` : '—';
    sep.classList.toggle('danger', !!(sf && sf.agent_ticks_below_d_safe > 0));
    const clear = $('k-clear');
    clear.textContent = sf ? `${fmt(sf.min_clearance, 'm', 3)}${sf.obstacle_penetrations ? ` · ${sf.obstacle_penetrations} inside` : ''}` : '—';
    clear.classList.toggle('danger', !!(sf && sf.obstacle_penetrations > 0));
    const thr = k ? k.connectivity.threshold : 0.4;
    const full = Math.max(thr * 1.5, 0.6);
    const v = k && k.connectivity.max !== null ? k.connectivity.max : 0;
    const bar = $('k-conn-bar');
    bar.style.width = `${Math.min(100, (100 * v) / full)}%`;
    bar.classList.toggle('over', v >= thr);
    $('k-conn-thr').style.left = `${(100 * thr) / full}%`;
    renderMission();
  }

  const xy = (p) => `(${Number(p[0]).toFixed(1)}, ${Number(p[1]).toFixed(1)})`;
  const str = (v) => (v === null || v === undefined ? '?' : String(v));
  function summary(e) {
    const d = e.data || {};
    const n = (a) => (Array.isArray(a) ? a.length : '?');
    switch (e.kind) {
      case 'goal': return `group ${str(d.group)} → ${Array.isArray(d.goal) ? xy(d.goal) : '?'}`;
      case 'plan': return `operator ${str(d.operator)} planned ${n(d.waypoints)} waypoints for group ${str(d.group)} (${str(d.status)})`;
      case 'split': return `group ${str(d.group)} split: ${n(d.members)} + ${n(d.new_members)} (new group ${str(d.new_group)})${d.reason ? ', ' + str(d.reason) : ''}`;
      case 'pin_change': return `group ${str(d.group)}: pin ${str(d.old)} → ${str(d.new)} (${str(d.reason)})`;
      case 'group_created': return `group ${str(d.group)}: ${n(d.members)} agents, pin ${str(d.pin)}`;
      case 'claim': return `${str(d.claimant)} took group ${str(d.group)}`;
      case 'release': return `${str(d.claimant)} released group ${str(d.group)}`;
      case 'stuck': return `group ${str(d.group)} stalled: ${str(d.reason)}`;
      case 'no_route': return `group ${str(d.group)}: no route to ${Array.isArray(d.goal) ? xy(d.goal) : '?'}`;
      default: return Object.keys(d).length ? JSON.stringify(d).slice(0, 100) : '';
    }
  }
  const WARN_KINDS = new Set(['stuck', 'no_route', 'claim_lost', 'merge_refused', 'agent_failed']);
  function renderEvents() {
    const dt = S.info ? S.info.dt : 0.02;
    const items = S.events.slice(-40).reverse().map((e) => el('li', { class: WARN_KINDS.has(e.kind) ? 'warn' : '' },
      el('span', { class: 't' }, `${(e.tick * dt).toFixed(1)} s`),
      el('span', null, el('span', { class: 'k' }, String(e.kind)), ' ', summary(e))));
    $('events').replaceChildren(...items);
  }

  function noteEvent(e) {
    const g = e.data ? e.data.group : undefined;
    if (typeof g !== 'number') return;
    if (e.kind === 'stuck') S.stalled[g] = e.tick;
    else if (e.kind === 'no_route') S.noRoute[g] = e.tick;
    else if ((e.kind === 'plan' && e.data.status === 'ok') || e.kind === 'goal') delete S.noRoute[g];
  }

  // One request at a time per poller: a slow answer must not be appended twice.
  function single(fn) {
    let busy = false;
    return async () => {
      if (busy) return;
      busy = true;
      try { await fn(); } finally { busy = false; }
    };
  }

  const pollEvents = single(async () => {
    const id = S.id;
    if (!id) return;
    try {
      const page = await api('GET', `${mpath('/events')}?since=${S.since}&limit=500`);
      if (S.id !== id) return;
      const fresh = page.events.filter((e) => e.seq >= S.since);
      for (const e of fresh) noteEvent(e);
      S.events.push(...fresh);
      if (S.events.length > 200) S.events.splice(0, S.events.length - 200);
      S.since = page.next;
      if (page.events.length) { renderEvents(); renderGroups(); }
    } catch (e) { /* retried below */ }
  });
  const pollMetrics = single(async () => {
    const id = S.id;
    if (!id) return;
    try {
      const k = await api('GET', mpath('/metrics'));
      if (S.id === id) { S.metrics = k; renderMetrics(); }
    } catch (e) { /* not live */ }
  });

  // ------------------------------------------------------------------ history: plots and scrubbing
  const COLS = ['tick', 'time', 'connectivity_max', 'tracking_error', 'min_separation', 'min_clearance', 'tick_rate', 'group_count'];
  const pollHistory = single(async () => {
    const id = S.id;
    if (!id) return;
    const h = S.hist;
    const since = h && h.tick.length ? h.tick[h.tick.length - 1] + 1 : 0;
    try {
      const page = await api('GET', `${mpath('/history')}?since=${since}`);
      if (S.id !== id) return;
      if (!h || S.hist !== h || page.stride_ticks !== h.stride_ticks || !since) {
        S.hist = page;
      } else {
        const last = h.tick.length ? h.tick[h.tick.length - 1] : -1;
        const from = page.tick.findIndex((t) => t > last);
        if (from >= 0) for (const c of COLS) h[c].push(...page[c].slice(from));
      }
      renderPlots(); renderScrub();
    } catch (e) { /* no history (yet) */ }
  });

  function renderPlots() {
    const h = S.hist;
    const x = h ? h.time : [];
    const col = (c) => (h ? h[c] : []);
    const last = (c) => { const a = col(c); for (let i = a.length - 1; i >= 0; i--) if (a[i] !== null) return a[i]; return null; };
    const cursor = S.frame && S.scrub !== null ? S.frame.time : null;
    PS.drawPlot($('plot-conn'), { x, lines: [{ y: col('connectivity_max'), color: '#2563eb' }], refs: h ? [{ y: h.connectivity_threshold, color: '#c2410c' }] : [], cursor });
    PS.drawPlot($('plot-track'), { x, lines: [{ y: col('tracking_error'), color: '#0f9f6e' }], refs: [], cursor });
    PS.drawPlot($('plot-safe'), { x, lines: [{ y: col('min_separation'), color: '#7c3aed' }, { y: col('min_clearance'), color: '#ea8a0c' }], refs: h ? [{ y: h.d_safe, color: '#c2410c' }] : [], cursor });
    PS.drawPlot($('plot-rate'), { x, lines: [{ y: col('tick_rate'), color: '#0e8fb0' }], refs: [], cursor });
    $('p-conn').textContent = h ? `${fmt(last('connectivity_max'))} / ${h.connectivity_threshold}` : '—';
    $('p-track').textContent = fmt(last('tracking_error'), 'm');
    $('p-safe').textContent = h ? `${fmt(last('min_separation'), 'm')} · ${fmt(last('min_clearance'), 'm')}` : '—';
    $('p-rate').textContent = fmt(last('tick_rate'), '/s', 0);
  }

  function renderScrub() {
    const h = S.hist;
    const sl = $('scrub');
    const n = h ? h.tick.length : 0;
    sl.disabled = n < 2;
    sl.min = '0';
    sl.max = String(Math.max(0, n - 1));
    if (S.scrub === null) sl.value = sl.max;
    $('live').classList.toggle('on', S.scrub === null);
    const dt = S.info ? S.info.dt : 0.02;
    $('scrub-label').textContent = S.scrub !== null ? `replay t = ${(S.scrub * dt).toFixed(1)} s` : n ? `live · ${n} samples over ${h.time[n - 1].toFixed(0)} s` : '—';
    const rp = $('replay');
    rp.hidden = S.scrub === null;
    rp.textContent = S.frame && S.scrub !== null ? `REPLAY · t = ${S.frame.time.toFixed(1)} s (tick ${S.frame.tick}) · goals are sent only live` : '';
  }

  let frameSeq = 0;
  async function seek(tick) {
    S.scrub = tick;
    renderScrub();
    const id = S.id;
    const seq = ++frameSeq;
    try {
      const f = await api('GET', `${mpath('/history/frame')}?tick=${tick}&trail=${TRAIL_S}`);
      if (S.id !== id || seq !== frameSeq || S.scrub === null) return;
      S.frame = f;
      renderScrub(); renderPlots(); draw();
    } catch (e) { fail(e); }
  }
  function goLive() {
    S.scrub = null; S.frame = null; frameSeq++;
    renderScrub(); renderPlots(); draw();
  }
  $('scrub').addEventListener('input', (ev) => {
    const h = S.hist;
    if (!h || !h.tick.length) return;
    const i = Number(ev.target.value);
    if (i >= h.tick.length - 1 && S.scrub !== null) { goLive(); return; }
    seek(h.tick[i]);
  });
  $('live').addEventListener('click', goLive);
  for (const id of ['plot-conn', 'plot-track', 'plot-safe', 'plot-rate']) {
    $(id).addEventListener('click', (ev) => {
      const h = S.hist;
      const c = $(id);
      if (!h || !h.time.length || !c._toTime) return;
      const t = c._toTime(ev.offsetX);
      let i = 0;
      while (i < h.time.length - 1 && h.time[i + 1] <= t) i++;
      seek(h.tick[i]);
    });
  }

  // ------------------------------------------------------------------ map
  const canvas = $('map');
  const map = PS.createMap(canvas);
  S.view = map.view;
  S.toScreen = map.toScreen;
  S.toWorld = map.toWorld;

  function scene() {
    if (!S.info) return null;
    const target = S.target === 'all' ? null : Number(S.target);
    const trailsOn = $('trails').checked;
    if (S.scrub !== null && S.frame) {
      const f = S.frame;
      const agents = f.q.map((q, i) => ({ q, group: f.group[i], pin: f.pin[i], failed: f.failed[i] }));
      return { map: S.info.map, agents, groups: [], edges: [], target, trails: trailsOn ? f.trail : [] };
    }
    const st = S.state;
    if (!st) return { map: S.info.map };
    const trails = trailsOn ? S.trail.filter((t) => t.tick < st.tick).map((t) => t.q) : [];
    return { map: S.info.map, agents: st.agents, groups: st.groups, edges: st.edges, target, trails };
  }
  function draw() {
    map.draw(scene());
    canvas.dataset.tick = S.state ? String(S.state.tick) : '';
    canvas.dataset.mode = S.scrub !== null ? 'replay' : 'live';
  }

  let pending = false;
  function schedule() {
    if (pending) return;
    pending = true;
    requestAnimationFrame(() => {
      pending = false; draw(); renderMission(); renderGroups();
      if (S.starting && S.state && S.starting.id === S.id) endProgress();
    });
  }

  // Zoom (wheel, buttons), pan (drag), click (a goal, or an agent's group).
  const center = () => [canvas.clientWidth / 2, canvas.clientHeight / 2];
  canvas.addEventListener('wheel', (ev) => { ev.preventDefault(); map.zoomAt(ev.offsetX, ev.offsetY, Math.exp(-ev.deltaY * 0.0015)); draw(); }, { passive: false });
  $('zoom-in').addEventListener('click', () => { map.zoomAt(...center(), 1.4); draw(); });
  $('zoom-out').addEventListener('click', () => { map.zoomAt(...center(), 1 / 1.4); draw(); });
  $('zoom-fit').addEventListener('click', () => { map.fit(S.info ? S.info.map.bounds : null); draw(); });
  $('trails').addEventListener('change', draw);
  let drag = null;
  canvas.addEventListener('mousedown', (ev) => { drag = { x: ev.offsetX, y: ev.offsetY, moved: 0 }; });
  window.addEventListener('mouseup', () => { setTimeout(() => { drag = null; }, 0); });
  canvas.addEventListener('mousemove', (ev) => {
    if (!S.view.b) return;
    if (drag && ev.buttons & 1) {
      const dx = ev.offsetX - drag.x;
      const dy = ev.offsetY - drag.y;
      drag.moved += Math.abs(dx) + Math.abs(dy);
      if (drag.moved > 4) { map.panBy(dx, dy); drag.x = ev.offsetX; drag.y = ev.offsetY; draw(); canvas.classList.add('panning'); }
    }
    const [x, y] = map.toWorld(ev.offsetX, ev.offsetY);
    $('cursor').textContent = `x ${x.toFixed(2)} m · y ${y.toFixed(2)} m${map.inBounds(x, y) ? '' : ' · outside the map'}`;
  });
  canvas.addEventListener('click', (ev) => {
    canvas.classList.remove('panning');
    if (drag && drag.moved > 4) return; // the end of a pan, not a click
    onMapClick(ev.offsetX, ev.offsetY);
  });

  function onMapClick(px, py) {
    if (!S.view.b || !S.id) return;
    if (S.scrub !== null) { toast('Replaying the past: press "live" to send goals', true); return; }
    if (!S.state) { toast('No state yet: wait for the mission to start', true); return; }
    for (const a of S.state.agents) {
      const [ax, ay] = map.toScreen(a.q[0], a.q[1]);
      if (!a.failed && a.group >= 0 && Math.hypot(ax - px, ay - py) < 9) {
        S.target = String(a.group); renderGroups(); draw();
        toast(`Goal target: group ${a.group}`);
        return;
      }
    }
    const [x, y] = map.toWorld(px, py);
    const b = S.info.map.bounds;
    if (!map.inBounds(x, y)) {
      toast(`(${x.toFixed(1)}, ${y.toFixed(1)}) is outside the map: goals must be in x ${b.xmin}…${b.xmax} m, y ${b.ymin}…${b.ymax} m`, true);
      return;
    }
    const goal = { x: Math.round(x * 100) / 100, y: Math.round(y * 100) / 100 };
    if (S.target === 'all') {
      S.pendingGoal = goal;
      $('confirm-text').textContent = `Send the whole swarm (${S.info.n_agents} agents) to (${goal.x.toFixed(2)}, ${goal.y.toFixed(2)})?`;
      $('confirm').hidden = false;
      $('confirm-yes').focus();
      return;
    }
    sendGoal(goal, S.target);
  }
  async function sendGoal(goal, target) {
    const path = target === 'all' ? mpath('/goal') : mpath(`/groups/${encodeURIComponent(target)}/goal`);
    try {
      const r = await api('POST', path, goal);
      S.lastGoal = r;
      toast(`Goal ${xy(r.goal)} for ${r.group === null ? 'the whole swarm' : 'group ' + r.group} from tick ${r.effective_tick}`);
    } catch (e) { fail(e); }
  }
  $('confirm-yes').addEventListener('click', () => {
    const g = S.pendingGoal;
    S.pendingGoal = null;
    $('confirm').hidden = true;
    if (g) sendGoal(g, 'all');
  });
  const cancelGoal = () => { S.pendingGoal = null; $('confirm').hidden = true; toast('Goal not sent'); };
  $('confirm-no').addEventListener('click', cancelGoal);
  document.addEventListener('keydown', (ev) => { if (ev.key === 'Escape' && !$('confirm').hidden) cancelGoal(); });
  $('goal-target').addEventListener('change', (ev) => { S.target = ev.target.value; renderGroups(); draw(); });
  $('mission-picker').addEventListener('change', (ev) => { if (ev.target.value) select(ev.target.value); });

  // ------------------------------------------------------------------ controls
  async function control(command, body) {
    if (!S.id) return;
    try {
      const r = await api('POST', mpath('/' + command), body);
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
    try { await api('DELETE', mpath()); toast(`Mission ${S.id} stopped; its record is kept`); refreshMissions(); } catch (e) { fail(e); }
  });

  // ------------------------------------------------------------------ start form and progress
  const dlg = $('new-mission');
  const formError = (text) => { $('form-error').textContent = text || ''; };
  $('new-mission-open').addEventListener('click', () => { formError(''); dlg.showModal(); });
  $('new-mission-cancel').addEventListener('click', () => dlg.close());
  const source = () => document.querySelector('input[name="source"]:checked').value;
  $('scenario-file').addEventListener('change', async (ev) => {
    const file = ev.target.files[0];
    S.upload = null;
    $('file-info').textContent = '';
    formError('');
    if (!file) return;
    document.querySelector('input[name="source"][value="file"]').checked = true;
    try {
      if (file.size > 1000000) throw new Error(`${file.name}: ${file.size} bytes; at most 1 MB`);
      const text = await file.text();
      const format = /\.json$/i.test(file.name) ? 'json' : 'toml';
      const parsed = await api('POST', '/scenarios/parse', { text, format, filename: file.name });
      S.upload = parsed;
      const plural = (n, what) => `${n} ${what}${n === 1 ? '' : 's'}`;
      $('file-info').textContent = `${parsed.name}: ${plural(parsed.n_agents, 'agent')}, ${plural(parsed.operators, 'operator')}, ${parsed.duration} s`;
    } catch (e) { formError(e.status === 401 ? 'Needs the admin token: ' + e.message : e.message); }
  });

  function requestBody() {
    const body = { pace: $('pace-picker').value };
    if ($('f-apc').value) body.agents_per_process = Number($('f-apc').value);  // else the gateway's default
    if (source() === 'file') {
      if (!S.upload) throw new Error('Pick a scenario file first (or choose a bundled scenario)');
      body.scenario = S.upload.scenario;
    } else {
      body.scenario = $('scenario-picker').value;
    }
    if ($('f-seed').value !== '') body.seed = Number($('f-seed').value);
    if ($('f-duration').value !== '') body.duration = Number($('f-duration').value);
    if ($('f-id').value.trim()) body.id = $('f-id').value.trim();
    return body;
  }

  $('new-mission-form').addEventListener('submit', async (ev) => {
    ev.preventDefault();
    let body;
    try { body = requestBody(); } catch (e) { formError(e.message); return; }
    formError('');
    $('new-mission-submit').disabled = true;
    showProgress(null, 'Starting the mission’s services…', 0.05);
    try {
      const m = await api('POST', '/missions', body);
      dlg.close();
      toast(`Mission ${m.id} starting`);
      await refreshMissions();
      select(m.id); // shows the progress while it is starting
      if (!S.starting) { S.starting = { id: m.id }; trackProgress(m.id); } // until its first state
    } catch (e) {
      endProgress();
      formError(e.status === 401 ? 'Needs the admin token: ' + e.message : e.message);
    } finally {
      $('new-mission-submit').disabled = false;
    }
  });

  function showProgress(id, text, fraction) {
    $('progress').hidden = false;
    $('progress-text').textContent = text;
    $('progress-bar').style.width = `${Math.round(100 * Math.max(0, Math.min(1, fraction)))}%`;
    $('progress').dataset.mission = id || '';
  }
  function endProgress() { S.starting = null; $('progress').hidden = true; }
  async function trackProgress(id) {
    for (let i = 0; i < 600 && S.starting && S.starting.id === id; i++) {
      if (S.state && S.id === id) break;
      try {
        const h = await api('GET', `/missions/${encodeURIComponent(id)}/health`);
        // the first state may have come (and ended the progress) while the request was out: never show
        // the box again over the running map
        if (!(S.starting && S.starting.id === id) || (S.state && S.id === id)) break;
        const n = h.expected.length;
        const up = h.alive.filter((a) => h.expected.includes(a)).length;
        if (h.status === 'failed' || h.status === 'stopped' || h.status === 'finished') {
          const m = S.missions.find((x) => x.id === id);
          toast(`Mission ${id} ${h.status}${m && m.detail ? ': ' + m.detail : ''}`, h.status === 'failed');
          break;
        }
        showProgress(id, up < n ? `Mission ${id}: ${up} of ${n} services up` : `Mission ${id}: all ${n} services up, waiting for the first state`, 0.1 + 0.85 * (up / Math.max(1, n)));
      } catch (e) { /* retried */ }
      await new Promise((r) => setTimeout(r, 400));
    }
    if (S.starting && S.starting.id === id) endProgress();
  }

  window.addEventListener('resize', () => { map.resize(); draw(); renderPlots(); });

  // ------------------------------------------------------------------ start
  map.fit(null);
  refreshScenarios();
  refreshMissions();
  renderPlots();
  setInterval(refreshMissions, 3000);
  setInterval(pollEvents, 1500);
  setInterval(pollMetrics, 1000);
  setInterval(pollHistory, 1000);
})();
