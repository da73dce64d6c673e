// plot.js - live IMU plots on a 2D canvas: per sensor one row with the accelerometer
// (m/s^2) and gyroscope (rad/s) x/y/z traces over the output's duration, redrawn as chunks
// arrive, with a cursor at the playback time and the generated part shaded (setShade), so the
// two seams are where the shading starts and ends. Each panel has an x/y/z legend in the trace
// colours. With no sensors it shows `emptyText` (the page sets it: "No IMU sensors chosen."
// only when none is ticked).

const AXIS = ['#ef4444', '#22c55e', '#3b82f6'];

export class ImuPlot {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    this.sensors = []; // {name, preset, channels, rate, rows, data: Float32Array}
    this.duration = 1;
    this.cursor = 0;
    this.draws = 0;
    this.shade = null; // [t0, t1] seconds of the generated frames
    this.emptyText = 'No IMU sensors chosen.';
  }

  setShade(t0, t1) {
    this.shade = t1 > t0 ? [t0, t1] : null;
    this.draw();
  }

  reset(names, presets, duration) {
    this.sensors = names.map((name, i) => ({ name, preset: presets[i], channels: 6, rate: 0, rows: 0, data: new Float32Array(0) }));
    this.duration = Math.max(duration, 1e-3);
    this.shade = null;
    this.draw();
  }

  add(chunk) {
    const s = this.sensors[chunk.sensor];
    if (!s) return;
    s.channels = chunk.channels;
    s.rate = chunk.rate;
    const need = (chunk.first + chunk.count) * chunk.channels;
    if (s.data.length < need) {
      const d = new Float32Array(Math.max(need, s.data.length * 2));
      d.set(s.data);
      s.data = d;
    }
    s.data.set(chunk.data, chunk.first * chunk.channels);
    s.rows = Math.max(s.rows, chunk.first + chunk.count);
    this.draw();
  }

  draw() {
    const { canvas, ctx } = this;
    const w = (canvas.width = canvas.clientWidth || 600);
    const rowH = 120, h = (canvas.height = Math.max(1, this.sensors.length) * rowH);
    ctx.fillStyle = '#0b1220';
    ctx.fillRect(0, 0, w, h);
    ctx.font = '11px system-ui, sans-serif';
    if (!this.sensors.length) {
      ctx.fillStyle = '#94a3b8';
      ctx.fillText(this.emptyText, 10, 20);
      return;
    }
    const half = (w - 20) / 2;
    this.sensors.forEach((s, i) => {
      const y0 = i * rowH;
      [[0, 'accel m/s²'], [3, 'gyro rad/s']].forEach(([c0, label], panel) => {
        const x0 = 10 + panel * half, pw = half - 10, top = y0 + 16, ph = rowH - 26;
        ctx.strokeStyle = '#334155';
        ctx.strokeRect(x0, top, pw, ph);
        ctx.fillStyle = '#cbd5e1';
        ctx.fillText(`${s.name} ${label}${s.rows ? ` (${s.rows} @ ${s.rate} Hz)` : ' (waiting for the transition)'}`, x0, y0 + 11);
        ['x', 'y', 'z'].forEach((a, c) => { // legend: the axis of each trace colour
          const lx = x0 + pw - 54 + c * 18;
          ctx.fillStyle = AXIS[c];
          ctx.fillRect(lx, y0 + 4, 7, 7);
          ctx.fillStyle = '#cbd5e1';
          ctx.fillText(a, lx + 9, y0 + 11);
        });
        if (!s.rows) return;
        let lo = Infinity, hi = -Infinity;
        for (let k = 0; k < s.rows; k++)
          for (let c = c0; c < c0 + 3; c++) { const v = s.data[k * s.channels + c]; lo = Math.min(lo, v); hi = Math.max(hi, v); }
        if (hi - lo < 1e-6) { hi += 1; lo -= 1; }
        const X = (t) => x0 + (t / this.duration) * pw, Y = (v) => top + ph - ((v - lo) / (hi - lo)) * ph;
        if (this.shade) {
          ctx.fillStyle = 'rgba(249, 115, 22, 0.14)'; // the gap's colour in the view
          ctx.fillRect(X(this.shade[0]), top, X(this.shade[1]) - X(this.shade[0]), ph);
        }
        for (let c = 0; c < 3; c++) {
          ctx.strokeStyle = AXIS[c];
          ctx.beginPath();
          for (let k = 0; k < s.rows; k++) {
            const x = X(k / s.rate), y = Y(s.data[k * s.channels + c0 + c]);
            if (k) ctx.lineTo(x, y); else ctx.moveTo(x, y);
          }
          ctx.stroke();
        }
        ctx.fillStyle = '#64748b';
        ctx.fillText(hi.toFixed(1), x0 + pw - 34, top + 10);
        ctx.fillText(lo.toFixed(1), x0 + pw - 34, top + ph - 2);
        ctx.strokeStyle = '#e2e8f0';
        ctx.beginPath();
        ctx.moveTo(X(this.cursor), top);
        ctx.lineTo(X(this.cursor), top + ph);
        ctx.stroke();
      });
    });
    this.draws++;
  }
}
