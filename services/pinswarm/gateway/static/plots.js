// Small time-series plots on canvas: PS.drawPlot(canvas, {x, lines, refs, cursor, unit}).
//   x: times (s); lines: [{y: values (null = gap), color}]; refs: [{y, color}] horizontal dashed lines
//   (thresholds); cursor: a time to mark (scrubbing) or null. Sets canvas.dataset.points (points drawn).
(() => {
  'use strict';
  const PS = (window.PS = window.PS || {});
  const PAD = { l: 38, r: 8, t: 6, b: 16 };

  function niceMax(v) {
    if (!(v > 0)) return 1;
    const p = Math.pow(10, Math.floor(Math.log10(v)));
    for (const m of [1, 2, 2.5, 5, 10]) if (v <= m * p) return m * p;
    return 10 * p;
  }
  const label = (v) => (Math.abs(v) >= 100 ? v.toFixed(0) : Math.abs(v) >= 10 ? v.toFixed(1) : v.toFixed(2));

  PS.drawPlot = function drawPlot(canvas, spec) {
    const dpr = window.devicePixelRatio || 1;
    const w = canvas.clientWidth;
    const h = canvas.clientHeight;
    if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
      canvas.width = Math.round(w * dpr);
      canvas.height = Math.round(h * dpr);
    }
    const ctx = canvas.getContext('2d');
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    const x = spec.x || [];
    let lo = 0;
    let hi = 0;
    for (const r of spec.refs || []) hi = Math.max(hi, r.y * 1.25);
    for (const line of spec.lines) {
      for (const v of line.y) {
        if (v === null || v === undefined || !Number.isFinite(v)) continue;
        hi = Math.max(hi, v);
        lo = Math.min(lo, v);
      }
    }
    hi = niceMax(hi);
    if (lo < 0) lo = -niceMax(-lo);
    const x0 = x.length ? x[0] : 0;
    const x1 = Math.max(x.length ? x[x.length - 1] : 1, x0 + 1);
    const px = (t) => PAD.l + ((t - x0) / (x1 - x0)) * (w - PAD.l - PAD.r);
    const py = (v) => PAD.t + ((hi - v) / (hi - lo)) * (h - PAD.t - PAD.b);
    canvas._toTime = (sx) => x0 + ((sx - PAD.l) / (w - PAD.l - PAD.r)) * (x1 - x0);

    // Axes: 0 / max on y, first / last time on x.
    ctx.strokeStyle = '#e3e6eb';
    ctx.lineWidth = 1;
    ctx.strokeRect(PAD.l, PAD.t, w - PAD.l - PAD.r, h - PAD.t - PAD.b);
    ctx.fillStyle = '#6b7280';
    ctx.font = '10px "DejaVu Sans", sans-serif';
    ctx.textAlign = 'right';
    ctx.textBaseline = 'top';
    ctx.fillText(label(hi), PAD.l - 4, PAD.t);
    ctx.textBaseline = 'bottom';
    ctx.fillText(label(lo), PAD.l - 4, h - PAD.b);
    ctx.textBaseline = 'top';
    ctx.textAlign = 'left';
    ctx.fillText(`${x0.toFixed(0)} s`, PAD.l, h - PAD.b + 2);
    ctx.textAlign = 'right';
    ctx.fillText(`${x1.toFixed(0)} s`, w - PAD.r, h - PAD.b + 2);

    for (const r of spec.refs || []) {
      ctx.setLineDash([4, 3]);
      ctx.strokeStyle = r.color;
      ctx.beginPath();
      ctx.moveTo(PAD.l, py(r.y));
      ctx.lineTo(w - PAD.r, py(r.y));
      ctx.stroke();
      ctx.setLineDash([]);
    }
    let points = 0;
    ctx.lineWidth = 1.6;
    for (const line of spec.lines) {
      ctx.strokeStyle = line.color;
      ctx.beginPath();
      let pen = false;
      for (let i = 0; i < x.length; i++) {
        const v = line.y[i];
        if (v === null || v === undefined || !Number.isFinite(v)) { pen = false; continue; }
        const X = px(x[i]);
        const Y = py(v);
        if (pen) ctx.lineTo(X, Y); else ctx.moveTo(X, Y);
        pen = true;
        points += 1;
      }
      ctx.stroke();
    }
    if (spec.cursor !== null && spec.cursor !== undefined) {
      ctx.strokeStyle = '#1f2430';
      ctx.lineWidth = 1;
      ctx.beginPath();
      ctx.moveTo(px(spec.cursor), PAD.t);
      ctx.lineTo(px(spec.cursor), h - PAD.b);
      ctx.stroke();
    }
    canvas.dataset.points = String(points);
  };
})();
