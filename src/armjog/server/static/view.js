// The workspace drawing: the reachable region, the near-singular rings, the floor and
// the box (drawn once per resize into a cached layer), then the arm, its trail, the
// commanded velocity and the hold-to-go target (every frame that has news).
//
// World coordinates are metres with y up and the base at the origin. Tools that work
// on the workspace (hold-to-go, click-to-go) get pointer events in world coordinates
// through `onPointer`. Planned paths (a go-to preview, a program, the move in
// progress) are overlays, drawn under the arm: `setOverlay(name, {points, ...})`.

const COLORS = {
  grid: "rgba(141, 160, 189, 0.08)",
  axis: "rgba(141, 160, 189, 0.22)",
  region: [34, 211, 238, 255],
  singular: "rgba(251, 191, 36, 0.85)",
  reach: "rgba(141, 160, 189, 0.35)",
  floor: "#64748b",
  box: "rgba(167, 139, 250, 0.8)",
  link1: "#cbd5e1",
  link2: "#e2e8f0",
  joint: "#0b1220",
  trail: [244, 114, 182],
  target: "#a7f3d0",
  refused: "#f87171",
  label: "rgba(141, 160, 189, 0.75)",
};

/** Overlay styles by name; a later name is drawn on top. */
export const OVERLAYS = {
  marks: { color: "#f8fafc", width: 1, dash: [2, 4], alpha: 0.7 },
  program: { color: "#c4b5fd", width: 2, dash: [7, 5], alpha: 0.9 },
  target: { color: "#a7f3d0", width: 2, dash: [6, 5], alpha: 0.9 },
  move: { color: "#fde68a", width: 3, dash: [], alpha: 0.95 },
};

export const STATUS_COLORS = {
  ok: "#22d3ee",
  scaled: "#38bdf8",
  near_singular: "#fbbf24",
  at_limit: "#fb923c",
  stopped: "#94a3b8",
  timeout: "#fbbf24",
  rejected: "#ef4444",
  fault: "#ef4444",
};

/** The trail: the last TRAIL_POINTS tip positions at least TRAIL_STEP_M apart. */
const TRAIL_POINTS = 400;
const TRAIL_STEP_M = 0.0005;
const VISIBLE_KEYS = ["x", "y", "alpha", "status", "cmd_vx", "cmd_vy", "manipulability"];
const MIN_RING_PX = 5;
const REGION_ALPHA = 0.22;
const PAD = { left: 28, right: 28, top: 64, bottom: 40 };

export class WorkspaceView {
  constructor(canvas, info) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.arm = info.arm;
    this.ws = info.workspace;
    this.telemetry = null;
    this.trail = [];
    this.target = null;
    this.targetStyle = "hold";
    this.overlays = {};
    this.pointerListeners = [];
    this.layer = document.createElement("canvas");
    this.mask = this.buildMask(this.ws.grid);
    this.dirty = true;
    // Narrow layouts size the stage from the workspace's shape (see style.css).
    const b = this.ws.bounds;
    const worldW = Math.max(b.x_max, 0) - Math.min(b.x_min, 0);
    const worldH = Math.max(b.y_max, 0) - Math.min(b.y_min, 0);
    canvas.parentElement.style.setProperty("--world-aspect", String(worldW / worldH));
    const observer = new ResizeObserver(() => this.resize());
    observer.observe(canvas);
    for (const el of Object.values(this.padElements())) if (el) observer.observe(el);
    this.bindPointer();
    this.resize();
    const frame = () => {
      if (this.dirty) this.draw();
      requestAnimationFrame(frame);
    };
    requestAnimationFrame(frame);
  }

  // ---------------------------------------------------------------- geometry
  resize() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, this.canvas.clientWidth);
    const h = Math.max(1, this.canvas.clientHeight);
    this.canvas.width = Math.round(w * dpr);
    this.canvas.height = Math.round(h * dpr);
    this.layer.width = this.canvas.width;
    this.layer.height = this.canvas.height;
    this.dpr = dpr;
    const b = this.ws.bounds;
    const x0 = Math.min(b.x_min, 0);
    const x1 = Math.max(b.x_max, 0);
    const y0 = Math.min(b.y_min, 0);
    const y1 = Math.max(b.y_max, 0);
    const pad = this.pads(h);
    // Narrow layouts make the stage as tall as the drawing plus this room (style.css).
    this.canvas.parentElement.style.setProperty("--pad-y", `${Math.ceil(pad.top + pad.bottom)}px`);
    const sx = (w - pad.left - pad.right) / (x1 - x0);
    const sy = (h - pad.top - pad.bottom) / (y1 - y0);
    this.scale = Math.max(1, Math.min(sx, sy)); // px per m
    this.ox = pad.left + (w - pad.left - pad.right - this.scale * (x1 - x0)) / 2 - this.scale * x0;
    this.oy = pad.top + (h - pad.top - pad.bottom - this.scale * (y1 - y0)) / 2 + this.scale * y1;
    this.drawLayer();
    this.dirty = true;
  }

  /** The toggle above the drawing and the legend below it. */
  padElements() {
    const stage = this.canvas.parentElement;
    return { mode: stage.querySelector(".mode"), legend: stage.querySelector(".legend") };
  }

  /**
   * Room kept clear around the drawing (CSS px): the fixed margins, or more where the
   * mode toggle or the legend need it (on a phone the toggle's buttons stack and the
   * legend wraps onto two lines; drawn under them, the arm would be hidden). The status
   * chips are not measured: they change size as the arm moves, and the drawing must
   * not rescale while jogging.
   */
  pads(h) {
    const pad = { ...PAD };
    const { mode, legend } = this.padElements();
    const top = this.canvas.getBoundingClientRect().top;
    if (mode) pad.top = Math.max(pad.top, mode.getBoundingClientRect().bottom - top + 8);
    if (legend) pad.bottom = Math.max(pad.bottom, top + h - legend.getBoundingClientRect().top + 6);
    return pad;
  }

  /** Screen (CSS px, canvas-relative) of world (m). */
  px(x, y) {
    return [this.ox + x * this.scale, this.oy - y * this.scale];
  }

  /** World (m) of a pointer event's client position. */
  toWorld(clientX, clientY) {
    const r = this.canvas.getBoundingClientRect();
    return { x: (clientX - r.left - this.ox) / this.scale, y: (this.oy - (clientY - r.top)) / this.scale };
  }

  // ---------------------------------------------------------------- static layer
  buildMask(grid) {
    const bits = Uint8Array.from(atob(grid.bits), (c) => c.charCodeAt(0));
    const mask = document.createElement("canvas");
    mask.width = grid.cols;
    mask.height = grid.rows;
    const mctx = mask.getContext("2d");
    const image = mctx.createImageData(grid.cols, grid.rows);
    const [r, g, b, a] = COLORS.region;
    for (let j = 0; j < grid.rows; j += 1) {
      for (let i = 0; i < grid.cols; i += 1) {
        const k = j * grid.cols + i;
        if (bits[k >> 3] & (0x80 >> (k & 7))) {
          const p = ((grid.rows - 1 - j) * grid.cols + i) * 4; // row 0 is the bottom
          image.data[p] = r;
          image.data[p + 1] = g;
          image.data[p + 2] = b;
          image.data[p + 3] = a;
        }
      }
    }
    mctx.putImageData(image, 0, 0);
    return mask;
  }

  drawLayer() {
    const ctx = this.layer.getContext("2d");
    const w = this.canvas.clientWidth;
    const h = this.canvas.clientHeight;
    ctx.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    this.drawGrid(ctx, w, h);

    // The reachable region, then the near-singular rings painted only inside it.
    const region = this.regionCanvas();
    ctx.save();
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.globalAlpha = REGION_ALPHA;
    ctx.drawImage(region, 0, 0);
    const rctx = region.getContext("2d");
    rctx.globalCompositeOperation = "source-in";
    rctx.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    const [cx, cy] = this.px(0, 0);
    // Each ring is drawn at least MIN_RING_PX wide: with a small band it is thin. One
    // path and one fill, because "source-in" clears everything outside what it draws.
    const min = MIN_RING_PX / this.scale;
    rctx.fillStyle = COLORS.singular;
    rctx.beginPath();
    for (let [r0, r1] of this.ws.singular_rings) {
      if (r1 <= r0) continue;
      if (r1 - r0 < min) {
        if (r0 <= this.ws.inner_reach) r1 = r0 + min;
        else r0 = r1 - min;
      }
      rctx.moveTo(cx + r1 * this.scale, cy);
      rctx.arc(cx, cy, r1 * this.scale, 0, 2 * Math.PI);
      rctx.moveTo(cx + Math.max(0, r0) * this.scale, cy);
      rctx.arc(cx, cy, Math.max(0, r0) * this.scale, 0, 2 * Math.PI, true);
    }
    rctx.fill("nonzero");
    ctx.globalAlpha = 1;
    ctx.drawImage(region, 0, 0);
    ctx.restore();

    // Reach circles.
    ctx.save();
    ctx.setLineDash([4, 6]);
    ctx.strokeStyle = COLORS.reach;
    ctx.lineWidth = 1;
    for (const r of [this.ws.reach, this.ws.inner_reach]) {
      if (r <= 0) continue;
      ctx.beginPath();
      ctx.arc(cx, cy, r * this.scale, 0, 2 * Math.PI);
      ctx.stroke();
    }
    ctx.restore();

    if (this.arm.floor_m !== null) this.drawFloor(ctx, w, h, this.arm.floor_m);
    if (this.arm.box) this.drawBox(ctx, this.arm.box);
  }

  /** The region mask, opaque, at device resolution. */
  regionCanvas() {
    const region = document.createElement("canvas");
    region.width = this.layer.width;
    region.height = this.layer.height;
    const rctx = region.getContext("2d");
    rctx.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    const g = this.ws.grid;
    const [gx, gy] = this.px(g.x_min, g.y_min + g.rows * g.cell);
    // The limits known exactly (reach, floor, box) clip the sampled mask, so those
    // edges are crisp; a slight blur softens the cell steps of the joint-limit edges.
    const [cx, cy] = this.px(0, 0);
    rctx.beginPath();
    rctx.arc(cx, cy, this.ws.reach * this.scale, 0, 2 * Math.PI);
    if (this.ws.inner_reach > 0) rctx.arc(cx, cy, this.ws.inner_reach * this.scale, 0, 2 * Math.PI, true);
    rctx.clip("nonzero");
    const b = this.ws.bounds;
    const [bx0, by1] = this.px(b.x_min, b.y_max);
    const [bx1, by0] = this.px(b.x_max, b.y_min);
    rctx.beginPath();
    rctx.rect(bx0, by1, bx1 - bx0, by0 - by1);
    rctx.clip();
    rctx.imageSmoothingEnabled = true;
    rctx.imageSmoothingQuality = "high";
    rctx.filter = `blur(${(0.5 * g.cell * this.scale).toFixed(2)}px)`;
    rctx.drawImage(this.mask, gx, gy, g.cols * g.cell * this.scale, g.rows * g.cell * this.scale);
    return rctx.canvas;
  }

  drawGrid(ctx, w, h) {
    const step = niceStep(80 / this.scale); // about 80 px between lines
    const [left, top] = [-this.ox / this.scale, this.oy / this.scale];
    const [right, bottom] = [(w - this.ox) / this.scale, (this.oy - h) / this.scale];
    ctx.lineWidth = 1;
    ctx.strokeStyle = COLORS.grid;
    ctx.beginPath();
    for (let x = Math.ceil(left / step) * step; x <= right; x += step) {
      const [sx] = this.px(x, 0);
      ctx.moveTo(Math.round(sx) + 0.5, 0);
      ctx.lineTo(Math.round(sx) + 0.5, h);
    }
    for (let y = Math.ceil(bottom / step) * step; y <= top; y += step) {
      const [, sy] = this.px(0, y);
      ctx.moveTo(0, Math.round(sy) + 0.5);
      ctx.lineTo(w, Math.round(sy) + 0.5);
    }
    ctx.stroke();
    ctx.strokeStyle = COLORS.axis;
    ctx.beginPath();
    const [ax, ay] = this.px(0, 0);
    ctx.moveTo(Math.round(ax) + 0.5, 0);
    ctx.lineTo(Math.round(ax) + 0.5, h);
    ctx.moveTo(0, Math.round(ay) + 0.5);
    ctx.lineTo(w, Math.round(ay) + 0.5);
    ctx.stroke();
    if (w >= 600) {
      // Bottom right, clear of the legend (which wraps on narrow screens).
      ctx.fillStyle = COLORS.label;
      ctx.font = "12px system-ui, sans-serif";
      ctx.textAlign = "right";
      ctx.fillText(`grid ${Math.round(step * 1000)} mm`, w - 12, h - 12);
    }
  }

  drawFloor(ctx, w, h, floor) {
    const [, fy] = this.px(0, floor);
    ctx.save();
    ctx.beginPath();
    ctx.rect(0, fy, w, h - fy);
    ctx.clip();
    ctx.strokeStyle = "rgba(100, 116, 139, 0.28)";
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (let x = -h; x < w + h; x += 12) {
      ctx.moveTo(x, fy);
      ctx.lineTo(x - (h - fy), h);
    }
    ctx.stroke();
    ctx.restore();
    ctx.strokeStyle = COLORS.floor;
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(0, fy);
    ctx.lineTo(w, fy);
    ctx.stroke();
  }

  drawBox(ctx, box) {
    const [x0, y1] = this.px(box.x_min_m, box.y_max_m);
    const [x1, y0] = this.px(box.x_max_m, box.y_min_m);
    ctx.save();
    ctx.setLineDash([8, 5]);
    ctx.strokeStyle = COLORS.box;
    ctx.lineWidth = 1.5;
    ctx.strokeRect(x0, y1, x1 - x0, y0 - y1);
    ctx.restore();
  }

  // ---------------------------------------------------------------- dynamic
  update(telemetry) {
    const before = this.telemetry;
    this.telemetry = telemetry;
    const last = this.trail[this.trail.length - 1];
    if (!last || Math.hypot(last.x - telemetry.x, last.y - telemetry.y) > TRAIL_STEP_M) {
      this.trail.push({ x: telemetry.x, y: telemetry.y });
      if (this.trail.length > TRAIL_POINTS) this.trail.shift();
    }
    // Redraw only when something visible changed: an idle page costs nothing.
    if (!before || VISIBLE_KEYS.some((k) => before[k] !== telemetry[k])) this.dirty = true;
  }

  /** Forget the tip's trail (the Clear trail button). */
  clearTrail() {
    this.trail = [];
    this.dirty = true;
  }

  /** The target marker: "hold" (hold-to-go), "goal" (a go-to target) or "refused". */
  setTarget(world, style = "hold") {
    this.target = world;
    this.targetStyle = style;
    this.dirty = true;
  }

  /** Draw (or with null, stop drawing) a path: {points: [[x, y], ...] m, dots?}. */
  setOverlay(name, overlay) {
    if (overlay && overlay.points && overlay.points.length > 0) this.overlays[name] = overlay;
    else delete this.overlays[name];
    this.dirty = true;
  }

  draw() {
    this.dirty = false;
    const ctx = this.ctx;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, this.canvas.width, this.canvas.height);
    ctx.drawImage(this.layer, 0, 0);
    ctx.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    for (const name of Object.keys(OVERLAYS)) {
      if (this.overlays[name]) this.drawOverlay(ctx, this.overlays[name], OVERLAYS[name]);
    }
    this.drawTrail(ctx);
    const t = this.telemetry;
    if (t) this.drawArm(ctx, t);
    if (this.target) this.drawTarget(ctx, t);
  }

  drawTrail(ctx) {
    const [r, g, b] = COLORS.trail;
    const n = this.trail.length;
    ctx.lineCap = "round";
    ctx.lineWidth = 3;
    for (let i = 1; i < n; i += 1) {
      const p = this.trail[i - 1];
      const q = this.trail[i];
      const fade = i / n; // older is fainter
      ctx.strokeStyle = `rgba(${r}, ${g}, ${b}, ${(0.2 + 0.7 * fade).toFixed(3)})`;
      ctx.beginPath();
      ctx.moveTo(...this.px(p.x, p.y));
      ctx.lineTo(...this.px(q.x, q.y));
      ctx.stroke();
    }
  }

  drawArm(ctx, t) {
    const base = this.px(0, 0);
    const elbow = this.px(this.arm.l1 * Math.cos(t.alpha), this.arm.l1 * Math.sin(t.alpha));
    const tip = this.px(t.x, t.y);
    const color = STATUS_COLORS[t.status] || STATUS_COLORS.ok;

    // Pedestal.
    ctx.fillStyle = "#334155";
    ctx.beginPath();
    ctx.moveTo(base[0] - 22, base[1] + 14);
    ctx.lineTo(base[0] + 22, base[1] + 14);
    ctx.lineTo(base[0] + 11, base[1]);
    ctx.lineTo(base[0] - 11, base[1]);
    ctx.closePath();
    ctx.fill();

    // Near a singularity: a halo on the elbow.
    if (t.manipulability < this.arm.singular_band) {
      ctx.fillStyle = "rgba(251, 191, 36, 0.25)";
      ctx.beginPath();
      ctx.arc(elbow[0], elbow[1], 18, 0, 2 * Math.PI);
      ctx.fill();
    }

    ctx.lineCap = "round";
    ctx.shadowColor = "rgba(0, 0, 0, 0.5)";
    ctx.shadowBlur = 8;
    ctx.strokeStyle = COLORS.link1;
    ctx.lineWidth = 12;
    line(ctx, base, elbow);
    ctx.strokeStyle = COLORS.link2;
    ctx.lineWidth = 9;
    line(ctx, elbow, tip);
    ctx.shadowBlur = 0;

    for (const [p, r] of [[base, 8], [elbow, 7]]) {
      ctx.fillStyle = COLORS.joint;
      ctx.strokeStyle = "#94a3b8";
      ctx.lineWidth = 2.5;
      ctx.beginPath();
      ctx.arc(p[0], p[1], r, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
    }

    // Commanded velocity.
    const speed = Math.hypot(t.cmd_vx, t.cmd_vy);
    if (speed > 1e-6) {
      const len = 26 + 60 * Math.min(1, speed / this.arm.max_tip_speed_mps);
      const ux = t.cmd_vx / speed;
      const uy = -t.cmd_vy / speed;
      const end = [tip[0] + ux * len, tip[1] + uy * len];
      ctx.strokeStyle = color;
      ctx.fillStyle = color;
      ctx.lineWidth = 3;
      line(ctx, [tip[0] + ux * 12, tip[1] + uy * 12], end);
      ctx.beginPath();
      ctx.moveTo(end[0] + ux * 8, end[1] + uy * 8);
      ctx.lineTo(end[0] - uy * 6, end[1] + ux * 6);
      ctx.lineTo(end[0] + uy * 6, end[1] - ux * 6);
      ctx.closePath();
      ctx.fill();
    }

    // The tip, coloured by status.
    ctx.fillStyle = color;
    ctx.strokeStyle = "#0b1220";
    ctx.lineWidth = 3;
    ctx.beginPath();
    ctx.arc(tip[0], tip[1], 8, 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
    if (t.status === "at_limit" || t.status === "fault") {
      ctx.strokeStyle = color;
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.arc(tip[0], tip[1], 14, 0, 2 * Math.PI);
      ctx.stroke();
    }
  }

  drawOverlay(ctx, overlay, style) {
    const points = overlay.points;
    ctx.save();
    ctx.globalAlpha = style.alpha;
    ctx.strokeStyle = style.color;
    ctx.fillStyle = style.color;
    ctx.lineWidth = style.width;
    ctx.lineJoin = "round";
    ctx.lineCap = "round";
    ctx.setLineDash(style.dash);
    ctx.beginPath();
    points.forEach(([x, y], i) => {
      const [sx, sy] = this.px(x, y);
      if (i === 0) ctx.moveTo(sx, sy);
      else ctx.lineTo(sx, sy);
    });
    ctx.stroke();
    ctx.setLineDash([]);
    for (const [x, y] of overlay.dots || []) {
      const [sx, sy] = this.px(x, y);
      ctx.beginPath();
      ctx.arc(sx, sy, 3.5, 0, 2 * Math.PI);
      ctx.fill();
    }
    ctx.restore();
  }

  drawTarget(ctx, t) {
    const [x, y] = this.px(this.target.x, this.target.y);
    ctx.strokeStyle = this.targetStyle === "refused" ? COLORS.refused : COLORS.target;
    ctx.lineWidth = 2;
    if (t && this.targetStyle !== "goal") {
      ctx.save();
      ctx.setLineDash([5, 5]);
      ctx.globalAlpha = 0.6;
      line(ctx, this.px(t.x, t.y), [x, y]);
      ctx.restore();
    }
    ctx.beginPath();
    ctx.arc(x, y, 11, 0, 2 * Math.PI);
    ctx.moveTo(x - 17, y);
    ctx.lineTo(x - 5, y);
    ctx.moveTo(x + 5, y);
    ctx.lineTo(x + 17, y);
    ctx.moveTo(x, y - 17);
    ctx.lineTo(x, y - 5);
    ctx.moveTo(x, y + 5);
    ctx.lineTo(x, y + 17);
    ctx.stroke();
  }

  // ---------------------------------------------------------------- pointer tools
  /** listener(type: "down" | "move" | "up", event, world) → true if it uses the pointer. */
  onPointer(listener) {
    this.pointerListeners.push(listener);
  }

  bindPointer() {
    const c = this.canvas;
    const dispatch = (type, event) => {
      const world = this.toWorld(event.clientX, event.clientY);
      let used = false;
      for (const listener of this.pointerListeners) used = listener(type, event, world) || used;
      return used;
    };
    c.addEventListener("pointerdown", (event) => {
      if (dispatch("down", event)) {
        event.preventDefault();
        try {
          c.setPointerCapture(event.pointerId);
        } catch {
          // a synthetic or already-gone pointer: track it without capture
        }
      }
    });
    c.addEventListener("pointermove", (event) => dispatch("move", event));
    for (const type of ["pointerup", "pointercancel", "lostpointercapture"]) {
      c.addEventListener(type, (event) => dispatch("up", event));
    }
    c.addEventListener("contextmenu", (event) => event.preventDefault());
  }
}

function line(ctx, p, q) {
  ctx.beginPath();
  ctx.moveTo(p[0], p[1]);
  ctx.lineTo(q[0], q[1]);
  ctx.stroke();
}

/** 1, 2 or 5 times a power of ten, at least `raw`. */
function niceStep(raw) {
  const p = 10 ** Math.floor(Math.log10(raw));
  for (const m of [1, 2, 5, 10]) if (m * p >= raw) return m * p;
  return 10 * p;
}
