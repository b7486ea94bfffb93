// The map canvas: view (fit, zoom about a point, pan), and the drawing of one scene.
//   PS.createMap(canvas) -> {fit(bounds), zoomAt(px, py, f), panBy(dx, dy), toScreen, toWorld, draw(scene)}
//   scene: {map (MapInfo), agents [{q, group, pin, failed}], groups [GroupState] (may be empty),
//           edges [[i, j]], target (group id or null), trails [[[x, y] by agent] oldest first]}
// Sets canvas.dataset.agents (agents drawn) and canvas.dataset.trail (trail segments drawn).
(() => {
  'use strict';
  const PS = (window.PS = window.PS || {});
  const COLORS = ['#2563eb', '#ea8a0c', '#0f9f6e', '#d6336c', '#7c3aed', '#0e8fb0', '#5d9c0a', '#dc2626'];
  PS.color = (gid) => (gid < 0 ? '#9aa3af' : COLORS[gid % COLORS.length]);
  PS.alpha = (hex, a) => {
    const n = parseInt(hex.slice(1), 16);
    return `rgba(${(n >> 16) & 255},${(n >> 8) & 255},${n & 255},${a})`;
  };
  const LEGEND_H = 34;
  const MIN_ZOOM = 0.5;
  const MAX_ZOOM = 40;

  PS.createMap = function createMap(canvas) {
    const ctx = canvas.getContext('2d');
    const V = { b: null, s: 1, ox: 0, oy: 0, dpr: 1, w: 0, h: 0, fitS: 1, zoomed: false };

    function size() {
      V.dpr = window.devicePixelRatio || 1;
      V.w = canvas.clientWidth;
      V.h = canvas.clientHeight;
      canvas.width = Math.round(V.w * V.dpr);
      canvas.height = Math.round(V.h * V.dpr);
    }
    function fit(bounds) {
      size();
      V.b = bounds;
      if (!bounds) return;
      const pad = 34;
      const W = bounds.xmax - bounds.xmin;
      const H = bounds.ymax - bounds.ymin;
      V.s = Math.max(1e-3, Math.min((V.w - 2 * pad) / W, (V.h - 2 * pad - LEGEND_H) / H));
      V.fitS = V.s;
      V.ox = (V.w - W * V.s) / 2;
      V.oy = (V.h - LEGEND_H - H * V.s) / 2;
      V.zoomed = false;
    }
    function resize() {
      if (!V.b || !V.zoomed) { fit(V.b); return; }
      const [cx, cy] = toWorld(V.w / 2, V.h / 2);
      size();
      V.ox = V.w / 2 - (cx - V.b.xmin) * V.s;
      V.oy = V.h / 2 - (V.b.ymax - cy) * V.s;
    }
    const toScreen = (x, y) => [V.ox + (x - V.b.xmin) * V.s, V.oy + (V.b.ymax - y) * V.s];
    const toWorld = (px, py) => [V.b.xmin + (px - V.ox) / V.s, V.b.ymax - (py - V.oy) / V.s];
    function zoomAt(px, py, f) {
      if (!V.b) return;
      const s = Math.min(MAX_ZOOM * V.fitS, Math.max(MIN_ZOOM * V.fitS, V.s * f));
      const [wx, wy] = toWorld(px, py);
      V.s = s;
      V.ox = px - (wx - V.b.xmin) * s;
      V.oy = py - (V.b.ymax - wy) * s;
      V.zoomed = true;
    }
    function panBy(dx, dy) { V.ox += dx; V.oy += dy; V.zoomed = true; }
    const inBounds = (x, y) => V.b && x >= V.b.xmin && x <= V.b.xmax && y >= V.b.ymin && y <= V.b.ymax;

    function drawMap(map) {
      const { b, s } = V;
      const [x0, y0] = toScreen(b.xmin, b.ymax);
      const [x1, y1] = toScreen(b.xmax, b.ymin);
      ctx.fillStyle = '#fbfcfd';
      ctx.fillRect(x0, y0, x1 - x0, y1 - y0);
      ctx.lineWidth = 1;
      const step = s < 6 ? 5 : 1; // grid of 1 m, 5 m when zoomed far out
      for (let gx = Math.ceil(b.xmin / step) * step; gx <= b.xmax; gx += step) {
        const [px] = toScreen(gx, 0);
        ctx.strokeStyle = gx % 5 === 0 ? '#e2e6ec' : '#f0f2f5';
        ctx.beginPath(); ctx.moveTo(px, y0); ctx.lineTo(px, y1); ctx.stroke();
      }
      for (let gy = Math.ceil(b.ymin / step) * step; gy <= b.ymax; gy += step) {
        const [, py] = toScreen(0, gy);
        ctx.strokeStyle = gy % 5 === 0 ? '#e2e6ec' : '#f0f2f5';
        ctx.beginPath(); ctx.moveTo(x0, py); ctx.lineTo(x1, py); ctx.stroke();
      }
      // Axis labels every 5 m (kept inside the canvas when zoomed in).
      ctx.fillStyle = '#9aa3af';
      ctx.font = '11px "DejaVu Sans", sans-serif';
      ctx.textAlign = 'center'; ctx.textBaseline = 'top';
      const ly = Math.min(y1 + 4, V.h - LEGEND_H - 14);
      for (let gx = Math.ceil(b.xmin / 5) * 5; gx <= b.xmax; gx += 5) ctx.fillText(`${gx} m`, toScreen(gx, 0)[0], ly);
      ctx.textAlign = 'right'; ctx.textBaseline = 'middle';
      const lx = Math.max(x0 - 5, 26);
      for (let gy = Math.ceil(b.ymin / 5) * 5; gy <= b.ymax; gy += 5) ctx.fillText(`${gy}`, lx, toScreen(0, gy)[1]);
      ctx.strokeStyle = '#c9cfd8';
      ctx.strokeRect(x0, y0, x1 - x0, y1 - y0);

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
      for (const a of map.areas || []) {  // filled outlines (their edges are walls, drawn above)
        ctx.fillStyle = '#cfd5de'; ctx.strokeStyle = '#a9b2bf'; ctx.lineWidth = Math.max(3, 0.12 * s);
        ctx.beginPath();
        a.forEach(([x, y], i) => { const [px, py] = toScreen(x, y); if (i) ctx.lineTo(px, py); else ctx.moveTo(px, py); });
        ctx.closePath(); ctx.fill(); ctx.stroke();
      }
      ctx.lineCap = 'butt';
    }

    function drawTrails(agents, trails) {
      let segs = 0;
      if (!trails || trails.length < 1) return 0;
      ctx.lineWidth = 1.6;
      for (let i = 0; i < agents.length; i++) {
        const a = agents[i];
        ctx.strokeStyle = PS.alpha(PS.color(a.group), 0.4);
        ctx.beginPath();
        let pen = false;
        for (const frame of trails) {
          const p = frame[i];
          if (!p) { pen = false; continue; }
          const [x, y] = toScreen(p[0], p[1]);
          if (pen) { ctx.lineTo(x, y); segs += 1; } else ctx.moveTo(x, y);
          pen = true;
        }
        const [x, y] = toScreen(a.q[0], a.q[1]);
        if (pen) { ctx.lineTo(x, y); segs += 1; }
        ctx.stroke();
      }
      return segs;
    }

    function drawGroups(groups) {
      for (const g of groups) {
        const col = PS.color(g.id);
        if (g.path.length > 1) {
          ctx.setLineDash([6, 5]); ctx.strokeStyle = PS.alpha(col, 0.75); ctx.lineWidth = 2;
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
    }

    function drawAgents(agents, pos, target) {
      const r = Math.max(4.5, 0.17 * V.s);
      if (target !== null) {
        ctx.fillStyle = PS.alpha(PS.color(target), 0.16);
        for (let i = 0; i < agents.length; i++) {
          if (agents[i].group !== target) continue;
          ctx.beginPath(); ctx.arc(pos[i][0], pos[i][1], r * 2.3, 0, 2 * Math.PI); ctx.fill();
        }
      }
      let drawn = 0;
      const order = agents.map((a, i) => i).sort((i, j) => Number(agents[i].pin) - Number(agents[j].pin));
      for (const i of order) {
        const a = agents[i];
        const [px, py] = pos[i];
        if (a.failed) {
          ctx.strokeStyle = '#9aa3af'; ctx.lineWidth = 2;
          ctx.beginPath(); ctx.moveTo(px - r, py - r); ctx.lineTo(px + r, py + r); ctx.moveTo(px + r, py - r); ctx.lineTo(px - r, py + r); ctx.stroke();
          continue;
        }
        ctx.fillStyle = PS.color(a.group);
        ctx.beginPath(); ctx.arc(px, py, a.pin ? r * 1.35 : r, 0, 2 * Math.PI); ctx.fill();
        ctx.lineWidth = a.pin ? 2.5 : 1.5;
        ctx.strokeStyle = a.pin ? '#1f2430' : '#ffffff';
        ctx.stroke();
        drawn += 1;
      }
      return drawn;
    }

    function draw(scene) {
      ctx.setTransform(1, 0, 0, 1, 0, 0);
      ctx.clearRect(0, 0, canvas.width, canvas.height);
      canvas.dataset.agents = '0';
      canvas.dataset.trail = '0';
      if (!V.b || !scene || !scene.map) return;
      ctx.setTransform(V.dpr, 0, 0, V.dpr, 0, 0);
      drawMap(scene.map);
      const agents = scene.agents || [];
      if (!agents.length) return;
      const pos = agents.map((a) => toScreen(a.q[0], a.q[1]));
      canvas.dataset.trail = String(drawTrails(agents, scene.trails));
      drawGroups(scene.groups || []);
      ctx.lineWidth = 1.4;
      for (const [i, j] of scene.edges || []) {
        const gi = agents[i].group;
        ctx.strokeStyle = gi === agents[j].group && gi >= 0 ? PS.alpha(PS.color(gi), 0.45) : 'rgba(120,128,140,0.35)';
        ctx.beginPath(); ctx.moveTo(pos[i][0], pos[i][1]); ctx.lineTo(pos[j][0], pos[j][1]); ctx.stroke();
      }
      const drawn = drawAgents(agents, pos, scene.target);
      ctx.font = '600 12px "DejaVu Sans", sans-serif'; ctx.textAlign = 'left'; ctx.textBaseline = 'bottom';
      for (const g of scene.groups || []) {
        if (!g.centroid) continue;
        const [cx, cy] = toScreen(g.centroid[0], g.centroid[1]);
        const label = `group ${g.id}${g.claimed_by ? ' · ' + g.claimed_by : ''}`; // fillText: never parsed
        const tw = ctx.measureText(label).width;
        ctx.fillStyle = 'rgba(255,255,255,0.85)';
        ctx.fillRect(cx + 14, cy - 34, tw + 10, 18);
        ctx.fillStyle = PS.color(g.id);
        ctx.fillText(label, cx + 19, cy - 18);
      }
      canvas.dataset.agents = String(drawn);
    }

    return { view: V, fit, resize, zoomAt, panBy, toScreen, toWorld, inBounds, draw };
  };
})();
