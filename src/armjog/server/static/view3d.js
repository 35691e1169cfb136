// The arm in 3D (three.js, served from the package: static/vendor/three).
//
// Drawn from the arm's own model as /api/state describes it: for a cylindrical arm the
// base yaw, the shoulder's offset from the yaw axis, the pair in the arm's plane and the
// tool (on a wrist pitch joint, or kept level); a planar arm stands in its own plane
// (the page's x to the right, its y up). Around it the floor, the box and the keep-out
// cylinder about the base, the tip's trail, the commanded velocity and the planned
// paths. World coordinates are the arm's: metres, x forward, y left, z up (REP 103).
// Orbit with the left button or one finger, pan with the right button or two fingers,
// zoom with the wheel or a pinch; top, side and front views on buttons.
//
// Rendering is on demand: a frame is drawn when the telemetry, the view or an overlay
// changed, so an idle page costs nothing. `frameStats()` says how long the page's own
// work per drawn frame took (for the frame-rate test).

import * as THREE from "three";
import { OrbitControls } from "./vendor/three/examples/jsm/controls/OrbitControls.js";

const COLORS = {
  background: 0x0b1220,
  grid: 0x1e293b,
  gridCentre: 0x334155,
  floor: 0x64748b,
  box: 0xa78bfa,
  keepOut: 0xf87171,
  base: 0x334155,
  link1: 0xcbd5e1,
  link2: 0xe2e8f0,
  tool: 0x94a3b8,
  joint: 0x0b1220,
  trail: 0xf472b6,
  command: 0x22d3ee,
  target: 0xa7f3d0,
  refused: 0xf87171,
  region: 0x22d3ee,
};

/** Overlay colours by name, as the 2D view's. */
const OVERLAY_COLORS = { marks: 0xf8fafc, program: 0xc4b5fd, target: 0xa7f3d0, move: 0xfde68a };

const STATUS_COLORS = {
  ok: 0x22d3ee,
  scaled: 0x38bdf8,
  near_singular: 0xfbbf24,
  at_limit: 0xfb923c,
  stopped: 0x94a3b8,
  timeout: 0xfbbf24,
  rejected: 0xef4444,
  fault: 0xef4444,
};

const VISIBLE_KEYS = ["x", "y", "z", "alpha", "beta", "yaw", "pitch", "status", "cmd_vx", "cmd_vy", "cmd_vz"];

function sameJoints(a, b) {
  if (!a || !b) return a === b;
  for (const k of Object.keys(a)) if (a[k] !== b[k]) return false;
  return true;
}

const TRAIL_POINTS = 400;
const TRAIL_STEP_M = 0.0005;
/** `adapt` draws fewer pixels below MIN_FPS while drawing every frame, more again at
 * MAX_FPS, never fewer than MIN_RESOLUTION of the screen's. */
const MIN_FPS = 50;
const MAX_FPS = 58;
const MIN_RESOLUTION = 0.5;
/** Heights at which a spatial arm's plane region is swept round the yaw's range. */
const REGION_LEVELS = 5;
/** Frames whose work time `frameStats` keeps. */
const FRAME_SAMPLES = 600;

/** Marching squares: for each case (bit 1 the lower-left cell, 2 the lower-right, 4 the
 * upper-right, 8 the upper-left), the square's edges (0 bottom, 1 right, 2 top, 3 left)
 * each outline segment joins. */
const SQUARES = [
  [], [[3, 0]], [[0, 1]], [[3, 1]], [[1, 2]], [[3, 0], [1, 2]], [[0, 2]], [[3, 2]],
  [[2, 3]], [[0, 2]], [[0, 1], [2, 3]], [[1, 2]], [[3, 1]], [[0, 1]], [[3, 0]], [],
];

/**
 * The outline of a region grid's set cells (/api/state's `workspace.grid`: a bitmask,
 * row-major from the bottom row, bit 7 of each byte first): marching squares through
 * the cells' centres, each vertex halfway between a set cell and an unset neighbour
 * (cells beyond the grid are unset). Segments [[u0, v0], [u1, v1]] in the grid's
 * coordinates, m.
 */
export function regionOutline(grid) {
  const bits = Uint8Array.from(atob(grid.bits), (c) => c.charCodeAt(0));
  const { cols, rows, cell } = grid;
  const on = (i, j) => {
    if (i < 0 || j < 0 || i >= cols || j >= rows) return 0;
    const k = j * cols + i;
    return bits[k >> 3] & (0x80 >> (k & 7)) ? 1 : 0;
  };
  const segments = [];
  for (let j = -1; j < rows; j += 1) {
    for (let i = -1; i < cols; i += 1) {
      const index = on(i, j) | (on(i + 1, j) << 1) | (on(i + 1, j + 1) << 2) | (on(i, j + 1) << 3);
      if (index === 0 || index === 15) continue;
      const u = grid.x_min + (i + 0.5) * cell; // the lower-left cell's centre
      const v = grid.y_min + (j + 0.5) * cell;
      const edge = [
        [u + cell / 2, v],
        [u + cell, v + cell / 2],
        [u + cell / 2, v + cell],
        [u, v + cell / 2],
      ];
      for (const [a, b] of SQUARES[index]) segments.push([edge[a], edge[b]]);
    }
  }
  return segments;
}

/** Whether this browser can draw WebGL (the 3D view needs it). */
export function webglAvailable() {
  try {
    const canvas = document.createElement("canvas");
    return Boolean(canvas.getContext("webgl2") || canvas.getContext("webgl"));
  } catch {
    return false;
  }
}

/**
 * The arm's geometry for drawing, from /api/state's `arm`: `points(telemetry)` gives the
 * base, shoulder, elbow, wrist and tool points in world coordinates (m).
 */
export class ArmShape {
  constructor(arm) {
    this.arm = arm;
    this.spatial = arm.kind === "cylindrical" ? arm.spatial : null;
    const s = this.spatial;
    this.l1 = arm.l1;
    this.l2 = arm.l2;
    this.relative = arm.elbow === "relative";
    this.shoulderRadial = s ? s.shoulder_radial_m : 0;
    this.shoulderHeight = s ? s.shoulder_height_m : 0;
    this.lateral = s ? s.tool_lateral_m : 0;
    this.wrist = Boolean(s && s.tool === "wrist");
    this.toolLength = s ? s.tool_length_m || 0 : 0;
    this.toolRadial = s ? s.tool_radial_m || 0 : 0;
    this.toolHeight = s ? s.tool_height_m || 0 : 0;
    this.roles = s ? s.roles : { alpha: "alpha", beta: "beta" };
    /** The farthest the tool point gets from the shoulder, m. */
    this.reach = this.l1 + this.l2 + this.toolLength + Math.hypot(this.toolRadial, this.toolHeight);
  }

  /** A joint's angle, rad: the joints dict by the role's name, else the telemetry key. */
  angle(t, role, key) {
    const name = this.roles[role];
    if (t.joints && name && typeof t.joints[name] === "number") return t.joints[name];
    return typeof t[key] === "number" ? t[key] : 0;
  }

  /** World point (x, y, z) of arm-plane point (u, z) at yaw psi. */
  world(psi, u, z) {
    const c = Math.cos(psi);
    const s = Math.sin(psi);
    const d = this.lateral;
    return new THREE.Vector3(u * c - d * s, u * s + d * c, z);
  }

  points(t) {
    if (!this.spatial) {
      // Planar: the arm's plane is the world's x-z plane, the page's y is up.
      const a = t.alpha;
      const e = [this.l1 * Math.cos(a), this.l1 * Math.sin(a)];
      const tip = new THREE.Vector3(t.x, 0, t.y);
      return {
        base: new THREE.Vector3(0, 0, 0),
        shoulder: new THREE.Vector3(0, 0, 0),
        elbow: new THREE.Vector3(e[0], 0, e[1]),
        wrist: tip.clone(),
        tool: tip,
      };
    }
    const psi = this.angle(t, "yaw", "yaw");
    const a = this.angle(t, "alpha", "alpha");
    const b = this.angle(t, "beta", "beta");
    const ba = this.relative ? a + b : b;
    const su = this.shoulderRadial;
    const sz = this.shoulderHeight;
    const eu = su + this.l1 * Math.cos(a);
    const ez = sz + this.l1 * Math.sin(a);
    const wu = eu + this.l2 * Math.cos(ba);
    const wz = ez + this.l2 * Math.sin(ba);
    let tu = this.toolRadial;
    let tz = this.toolHeight;
    if (this.wrist) {
      const theta = this.angle(t, "pitch", "wrist");
      const phi = this.relative ? ba + theta : theta;
      tu = this.toolLength * Math.cos(phi);
      tz = this.toolLength * Math.sin(phi);
    }
    return {
      base: this.world(psi, 0, 0),
      shoulder: this.world(psi, su, sz),
      elbow: this.world(psi, eu, ez),
      wrist: this.world(psi, wu, wz),
      tool: this.world(psi, wu + tu, wz + tz),
    };
  }

  /** The tool point of telemetry `t` as the loop reports it (m, world). */
  reported(t) {
    return this.spatial ? new THREE.Vector3(t.x, t.y, t.z || 0) : new THREE.Vector3(t.x, 0, t.y);
  }

  /** A path point ([x, y] of a planar arm, [x, y, z] of a spatial one) in the world. */
  pathPoint(p) {
    return p.length >= 3 ? new THREE.Vector3(p[0], p[1], p[2]) : this.spatial
      ? new THREE.Vector3(p[0], p[1], 0)
      : new THREE.Vector3(p[0], 0, p[1]);
  }
}

/** A cylinder mesh from a to b (unit geometry, scaled), with a material. */
function rod(radius, material) {
  const geometry = new THREE.CylinderGeometry(radius, radius, 1, 20, 1);
  geometry.rotateX(Math.PI / 2); // along z, so lookAt points it
  return new THREE.Mesh(geometry, material);
}

function placeRod(mesh, a, b) {
  const length = a.distanceTo(b);
  mesh.visible = length > 1e-6;
  if (!mesh.visible) return;
  mesh.position.copy(a).add(b).multiplyScalar(0.5);
  mesh.scale.set(1, 1, length);
  mesh.lookAt(b);
}

export class WorkspaceView3D {
  constructor(canvas, info) {
    this.canvas = canvas;
    this.arm = info.arm;
    this.shape = new ArmShape(info.arm);
    this.bounds = info.workspace ? info.workspace.bounds : null;
    this.telemetry = null;
    this.trail = [];
    this.overlays = {};
    this.target = null;
    this.dirty = true;
    this.visible = true;
    this.frameWorkMs = [];
    this.frames = 0;
    this.resolution = 1; // of the screen's pixels (see adapt)
    this.adaptive = true;
    this.window = null;

    const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: false });
    renderer.setClearColor(COLORS.background, 1);
    this.renderer = renderer;
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.005, 20);
    this.camera.up.set(0, 0, 1);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.enableDamping = false;
    this.controls.addEventListener("change", () => {
      this.dirty = true;
    });
    this.controls.addEventListener("start", () => {
      this.userMoved = true;
    });
    this.scene.add(new THREE.HemisphereLight(0xe2e8f0, 0x1e293b, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(1, -1.5, 2.5);
    this.scene.add(sun);

    this.buildSurroundings();
    this.buildRegion(info.workspace ? info.workspace.grid : null);
    this.buildArm();
    this.buildDynamic();
    this.setView("perspective");

    const observer = new ResizeObserver(() => this.resize());
    observer.observe(canvas);
    this.resize();
    const frame = (now) => {
      this.frames += 1;
      // (adapt first: a resize clears the canvas, and then this frame draws it again)
      if (this.adaptive) this.adapt(now, this.dirty && this.visible);
      if (this.dirty && this.visible) this.draw(now);
      requestAnimationFrame(frame);
    };
    requestAnimationFrame(frame);
  }

  // ---------------------------------------------------------------- the scene
  /** The extent to frame: the reach about the shoulder, cut by the box. */
  extent() {
    const s = this.shape;
    const r = s.reach + Math.abs(s.shoulderRadial);
    if (!s.spatial) {
      // The flat drawing's bounds (the reach cut by the floor and the box), stood up.
      const b = this.bounds || { x_min: -r, x_max: r, y_min: -r, y_max: r };
      return {
        min: new THREE.Vector3(Math.min(b.x_min, 0), -0.02, Math.min(b.y_min, 0)),
        max: new THREE.Vector3(Math.max(b.x_max, 0), 0.02, Math.max(b.y_max, 0)),
      };
    }
    const min = new THREE.Vector3(-r, -r, Math.min(0, s.shoulderHeight - s.reach));
    const max = new THREE.Vector3(r, r, s.shoulderHeight + s.reach);
    const box = this.arm.box;
    if (box) {
      min.max(new THREE.Vector3(box.x_min_m, box.y_min_m, box.z_min_m ?? -Infinity));
      max.min(new THREE.Vector3(box.x_max_m, box.y_max_m, box.z_max_m ?? Infinity));
    }
    if (this.arm.floor_m !== null && this.arm.floor_m !== undefined) min.z = Math.max(min.z, Math.min(this.arm.floor_m, 0));
    return { min, max };
  }

  buildSurroundings() {
    const s = this.shape;
    const arm = this.arm;
    const { min, max } = this.extent();
    const span = Math.max(max.x - min.x, max.y - min.y, max.z - min.z);
    this.span = span;
    const floorZ = arm.floor_m ?? null;
    // The ground grid: on the floor of a spatial arm (at z = 0 without one), through
    // the base of a planar one, 5 cm squares.
    const groundZ = s.spatial ? Math.min(0, floorZ ?? 0) : 0;
    const size = Math.ceil((span * 1.2) / 0.05) * 0.05;
    const grid = new THREE.GridHelper(size, Math.round(size / 0.05), COLORS.gridCentre, COLORS.grid);
    grid.rotation.x = Math.PI / 2; // GridHelper lies in x-z: stand it in x-y
    grid.position.z = groundZ;
    if (!s.spatial) grid.visible = false;
    this.scene.add(grid);
    // The floor: a plane the tool point may not go below.
    if (floorZ !== null) {
      const material = new THREE.MeshBasicMaterial({
        color: COLORS.floor,
        transparent: true,
        opacity: 0.16,
        side: THREE.DoubleSide,
        depthWrite: false,
      });
      let floor;
      if (s.spatial) {
        floor = new THREE.Mesh(new THREE.PlaneGeometry(max.x - min.x, max.y - min.y), material);
        floor.position.set((max.x + min.x) / 2, (max.y + min.y) / 2, floorZ);
      } else {
        floor = new THREE.Mesh(new THREE.PlaneGeometry(max.x - min.x, 0.12), material);
        floor.rotation.x = Math.PI / 2;
        floor.position.set((max.x + min.x) / 2, 0, floorZ);
      }
      floor.name = "floor";
      this.scene.add(floor);
    }
    // The box the tool point must stay in.
    const box = arm.box;
    if (box) {
      const lo = s.spatial
        ? new THREE.Vector3(box.x_min_m, box.y_min_m, box.z_min_m ?? min.z)
        : new THREE.Vector3(box.x_min_m, -0.01, box.y_min_m);
      const hi = s.spatial
        ? new THREE.Vector3(box.x_max_m, box.y_max_m, box.z_max_m ?? max.z)
        : new THREE.Vector3(box.x_max_m, 0.01, box.y_max_m);
      const helper = new THREE.Box3Helper(new THREE.Box3(lo, hi), COLORS.box);
      helper.name = "box";
      this.scene.add(helper);
    }
    // The keep-out about the base's axis.
    const keepOut = arm.keep_out_radius_m;
    if (s.spatial && keepOut) {
      const height = max.z - Math.max(min.z, floorZ ?? min.z);
      const geometry = new THREE.CylinderGeometry(keepOut, keepOut, height, 40, 1, true);
      geometry.rotateX(Math.PI / 2);
      const mesh = new THREE.Mesh(
        geometry,
        new THREE.MeshBasicMaterial({
          color: COLORS.keepOut,
          transparent: true,
          opacity: 0.1,
          side: THREE.DoubleSide,
          depthWrite: false,
        }),
      );
      mesh.position.z = max.z - height / 2;
      mesh.name = "keep-out";
      this.scene.add(mesh);
      const rings = new THREE.EdgesGeometry(geometry, 30);
      const edges = new THREE.LineSegments(rings, new THREE.LineBasicMaterial({ color: COLORS.keepOut, transparent: true, opacity: 0.5 }));
      edges.position.copy(mesh.position);
      this.scene.add(edges);
    }
  }

  /**
   * The reachable region (/api/state's `workspace.grid`), outlined. A planar arm's is
   * the flat drawing's, in its plane. A spatial arm's is the region of the arm's own
   * vertical plane (u out from the yaw axis, z; the start pose's pitch held), the same
   * at every yaw: drawn in the arm's plane, it turns with the base (see place), and its
   * sections at a few heights are swept round the yaw joint's range as faint arcs.
   */
  buildRegion(grid) {
    for (const object of [this.region, this.regionSweep]) {
      if (!object) continue;
      this.scene.remove(object);
      object.geometry.dispose();
      object.material.dispose();
    }
    this.region = null;
    this.regionSweep = null;
    this.regionGrid = grid;
    this.dirty = true;
    if (!grid) return;
    const segments = regionOutline(grid);
    const spatial = Boolean(this.shape.spatial);
    const d = spatial ? grid.lateral || 0 : 0;
    const positions = new Float32Array(segments.length * 6);
    segments.forEach(([[u0, v0], [u1, v1]], k) => positions.set([u0, d, v0, u1, d, v1], k * 6));
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(positions, 3));
    const material = new THREE.LineBasicMaterial({ color: COLORS.region, transparent: true, opacity: 0.75 });
    this.region = new THREE.LineSegments(geometry, material);
    this.region.name = "region";
    this.region.frustumCulled = false;
    this.scene.add(this.region);
    if (!spatial) return;
    this.region.rotation.z = this.telemetry ? this.shape.angle(this.telemetry, "yaw", "yaw") : grid.yaw || 0;
    this.regionSweep = this.sweptSections(grid);
    if (this.regionSweep) this.scene.add(this.regionSweep);
  }

  /** Faint arcs: the plane region's edges in u at a few heights (REGION_LEVELS rows),
   * swept round the yaw joint's range; null for a yaw without a range. */
  sweptSections(grid) {
    const joint = this.arm.joints ? this.arm.joints[this.shape.roles.yaw] : null;
    if (!joint || typeof joint.min_deg !== "number" || typeof joint.max_deg !== "number") return null;
    const lo = THREE.MathUtils.degToRad(joint.min_deg);
    const hi = THREE.MathUtils.degToRad(Math.min(joint.max_deg, joint.min_deg + 360));
    const bits = Uint8Array.from(atob(grid.bits), (c) => c.charCodeAt(0));
    const { cols, rows, cell } = grid;
    const on = (i, j) => {
      if (i < 0 || i >= cols) return false;
      const k = j * cols + i;
      return Boolean(bits[k >> 3] & (0x80 >> (k & 7)));
    };
    const used = [];
    for (let j = 0; j < rows; j += 1) {
      for (let i = 0; i < cols; i += 1) {
        if (on(i, j)) {
          used.push(j);
          break;
        }
      }
    }
    if (used.length === 0) return null;
    const levels = new Set();
    for (let k = 0; k < REGION_LEVELS; k += 1) {
      levels.add(used[Math.round(((k + 0.5) / REGION_LEVELS) * (used.length - 1))]);
    }
    const steps = Math.max(8, Math.ceil(((hi - lo) / (2 * Math.PI)) * 48)); // 7.5° chords
    const points = [];
    for (const j of levels) {
      const z = grid.y_min + (j + 0.5) * cell;
      for (let i = 0; i <= cols; i += 1) {
        if (on(i, j) === on(i - 1, j)) continue; // an edge of the row's runs: halfway between
        const u = grid.x_min + i * cell;
        for (let k = 0; k < steps; k += 1) {
          const a = this.shape.world(lo + ((hi - lo) * k) / steps, u, z);
          const b = this.shape.world(lo + ((hi - lo) * (k + 1)) / steps, u, z);
          points.push(a.x, a.y, a.z, b.x, b.y, b.z);
        }
      }
    }
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(points), 3));
    const material = new THREE.LineBasicMaterial({ color: COLORS.region, transparent: true, opacity: 0.22, depthWrite: false });
    const sweep = new THREE.LineSegments(geometry, material);
    sweep.name = "region-sweep";
    return sweep;
  }

  /** The region outline's vertices in the world, m (pairs make segments): for tests. */
  regionPoints() {
    if (!this.region) return [];
    this.region.updateMatrixWorld();
    const position = this.region.geometry.getAttribute("position");
    const out = [];
    for (let k = 0; k < position.count; k += 1) {
      const v = new THREE.Vector3().fromBufferAttribute(position, k).applyMatrix4(this.region.matrixWorld);
      out.push([v.x, v.y, v.z]);
    }
    return out;
  }

  buildArm() {
    const s = this.shape;
    const r = Math.max(0.004, s.reach * 0.03); // the links' radius
    const mat = (color) => new THREE.MeshLambertMaterial({ color });
    this.group = new THREE.Group();
    this.group.name = "arm";
    const base = new THREE.Mesh(new THREE.CylinderGeometry(r * 3, r * 3.6, r * 2, 32), mat(COLORS.base));
    base.geometry.rotateX(Math.PI / 2);
    base.position.z = r;
    this.group.add(base);
    this.post = rod(r * 1.3, mat(COLORS.base)); // the yaw axis up to the shoulder
    this.offset = rod(r * 1.1, mat(COLORS.base)); // out to the shoulder axis
    this.link1 = rod(r, mat(COLORS.link1));
    this.link2 = rod(r * 0.85, mat(COLORS.link2));
    this.tool = rod(r * 0.6, mat(COLORS.tool));
    this.joints = ["shoulder", "elbow", "wrist"].map(() => {
      const j = new THREE.Mesh(new THREE.SphereGeometry(r * 1.25, 20, 14), mat(COLORS.joint));
      this.group.add(j);
      return j;
    });
    this.tipMaterial = new THREE.MeshBasicMaterial({ color: STATUS_COLORS.ok });
    this.tip = new THREE.Mesh(new THREE.SphereGeometry(r * 1.1, 20, 14), this.tipMaterial);
    this.tip.name = "tip";
    for (const m of [this.post, this.offset, this.link1, this.link2, this.tool, this.tip]) this.group.add(m);
    this.group.visible = false; // until the first telemetry
    this.scene.add(this.group);
  }

  buildDynamic() {
    const line = (color, n, opacity = 0.9) => {
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(n * 3), 3));
      geometry.setDrawRange(0, 0);
      const object = new THREE.Line(geometry, new THREE.LineBasicMaterial({ color, transparent: true, opacity }));
      object.frustumCulled = false;
      this.scene.add(object);
      return object;
    };
    this.trailLine = line(COLORS.trail, TRAIL_POINTS);
    this.overlayLines = {};
    this.arrow = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 0.05, COLORS.command);
    this.arrow.visible = false;
    this.scene.add(this.arrow);
    this.targetMarker = new THREE.Mesh(
      new THREE.SphereGeometry(Math.max(0.004, this.shape.reach * 0.025), 16, 12),
      new THREE.MeshBasicMaterial({ color: COLORS.target, transparent: true, opacity: 0.8 }),
    );
    this.targetMarker.visible = false;
    this.scene.add(this.targetMarker);
  }

  // ---------------------------------------------------------------- the camera
  /** Where the camera looks from: "perspective" (front-left, above), "top", "side", "front". */
  setView(name) {
    const s = this.shape;
    const { min, max } = this.extent();
    if (s.spatial) {
      // Frame where the tool goes most: out to 0.8 of the reach and up to the shoulder
      // plus 0.6 of it (the box and the keep-out may reach beyond the frame).
      const r = 0.8 * (s.reach + Math.abs(s.shoulderRadial));
      min.max(new THREE.Vector3(-r, -r, -Infinity));
      max.min(new THREE.Vector3(r, r, s.shoulderHeight + 0.6 * s.reach));
    }
    const centre = min.clone().add(max).multiplyScalar(0.5);
    const directions = {
      perspective: new THREE.Vector3(1.0, -1.3, 0.85),
      top: new THREE.Vector3(0.0001, 0, 1),
      side: new THREE.Vector3(0, -1, 0.0001),
      front: new THREE.Vector3(1, 0, 0.0001),
    };
    if (!s.spatial) directions.perspective = new THREE.Vector3(0.35, -1.2, 0.45);
    const d = (directions[name] || directions.perspective).normalize();
    const distance = this.fitDistance(min, max, centre, d);
    this.camera.position.copy(centre).addScaledVector(d, distance);
    this.controls.target.copy(centre);
    this.controls.update();
    this.viewName = name;
    this.userMoved = false;
    this.dirty = true;
  }

  /** How far from `centre` along `d` the camera must be for the box [min, max] to fit
   * the view (with 5% to spare). */
  fitDistance(min, max, centre, d) {
    const worldUp = new THREE.Vector3(0, 0, 1);
    const right = new THREE.Vector3().crossVectors(d, worldUp);
    if (right.lengthSq() < 1e-12) right.set(0, -1, 0);
    right.normalize();
    const up = new THREE.Vector3().crossVectors(right, d).normalize();
    const tv = Math.tan(THREE.MathUtils.degToRad(this.camera.fov / 2));
    const th = tv * Math.max(0.2, this.camera.aspect);
    let distance = 0;
    for (const x of [min.x, max.x]) {
      for (const y of [min.y, max.y]) {
        for (const z of [min.z, max.z]) {
          const v = new THREE.Vector3(x, y, z).sub(centre);
          const need = v.dot(d) + Math.max(Math.abs(v.dot(up)) / tv, Math.abs(v.dot(right)) / th);
          distance = Math.max(distance, need);
        }
      }
    }
    return 1.05 * distance;
  }

  resize() {
    const w = Math.max(1, this.canvas.clientWidth);
    const h = Math.max(1, this.canvas.clientHeight);
    // At most 2 device pixels per CSS pixel: sharp enough, and the frame stays cheap.
    this.renderer.setPixelRatio(this.pixelRatio());
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    // A new shape: frame the view again, unless the user has moved it since.
    if (this.viewName && !this.userMoved) this.setView(this.viewName);
    this.dirty = true;
  }

  /** Device pixels per CSS pixel drawn: the screen's (at most 2), times the resolution
   * `adapt` chose. */
  pixelRatio() {
    return Math.min(2, window.devicePixelRatio || 1) * this.resolution;
  }

  /**
   * Keep the frame rate while drawing (jogging, orbiting): where the browser's frames
   * came slower than MIN_FPS over a second in which the view drew, draw fewer pixels
   * (down to MIN_RESOLUTION of the screen's); where they came at MAX_FPS for three
   * seconds of drawing, more again. A software renderer (no GPU) is where this matters.
   */
  adapt(now, drew) {
    const w = this.window;
    if (!w || now - w.lastDraw > 250) {
      // idle for a while (or the first frame): start a new window at the next draw
      this.window = drew ? { start: now, frames: 0, draws: 1, lastDraw: now } : null;
      return;
    }
    w.frames += 1;
    if (drew) {
      w.draws += 1;
      w.lastDraw = now;
    }
    const seconds = (now - w.start) / 1000;
    const fps = w.frames / seconds;
    let next = this.resolution;
    if (seconds >= 1 && fps < MIN_FPS) next = Math.max(MIN_RESOLUTION, this.resolution * 0.8);
    else if (seconds >= 3 && fps >= MAX_FPS) next = Math.min(1, this.resolution * 1.25);
    else if (seconds < 3) return;
    this.window = { start: now, frames: 0, draws: 0, lastDraw: now };
    if (next !== this.resolution) {
      this.resolution = next;
      this.resize();
    }
  }

  setVisible(visible) {
    this.visible = visible;
    if (visible) {
      this.resize();
      this.dirty = true;
    }
  }

  // ---------------------------------------------------------------- what changes
  update(telemetry) {
    const before = this.telemetry;
    this.telemetry = telemetry;
    const p = this.shape.reported(telemetry);
    const last = this.trail[this.trail.length - 1];
    if (!last || last.distanceTo(p) > TRAIL_STEP_M) {
      this.trail.push(p);
      if (this.trail.length > TRAIL_POINTS) this.trail.shift();
      this.trailChanged = true;
    }
    // Redraw only when something visible changed: an idle page costs nothing.
    if (!before || this.trailChanged || VISIBLE_KEYS.some((k) => before[k] !== telemetry[k])) this.dirty = true;
    else if (before.joints !== telemetry.joints && !sameJoints(before.joints, telemetry.joints)) this.dirty = true;
  }

  clearTrail() {
    this.trail = [];
    this.trailChanged = true;
    this.dirty = true;
  }

  /** The target marker (a point [x, y] or {x, y[, z]}), or null. */
  setTarget(world, style = "hold") {
    this.target = world ? { world, style } : null;
    this.dirty = true;
  }

  /** Draw (or with null, stop drawing) a path: {points: [[x, y(, z)], ...] m}. */
  setOverlay(name, overlay) {
    let object = this.overlayLines[name];
    const points = overlay && overlay.points ? overlay.points : [];
    if (points.length === 0) {
      if (object) object.visible = false;
      this.dirty = true;
      return;
    }
    if (!object || object.userData.capacity < points.length) {
      if (object) {
        this.scene.remove(object);
        object.geometry.dispose();
      }
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(points.length * 3), 3));
      const material = new THREE.LineBasicMaterial({ color: OVERLAY_COLORS[name] || 0xffffff, transparent: true, opacity: 0.9 });
      object = new THREE.Line(geometry, material);
      object.frustumCulled = false;
      object.userData.capacity = points.length;
      this.overlayLines[name] = object;
      this.scene.add(object);
    }
    const position = object.geometry.getAttribute("position");
    points.forEach((p, i) => {
      const v = this.shape.pathPoint(p);
      position.setXYZ(i, v.x, v.y, v.z);
    });
    position.needsUpdate = true;
    object.geometry.setDrawRange(0, points.length);
    object.visible = true;
    this.dirty = true;
  }

  // ---------------------------------------------------------------- drawing
  place(t) {
    const pts = this.shape.points(t);
    this.points = pts;
    // The post runs up the yaw axis to the shoulder's height, then out to the shoulder.
    const axisTop = this.shape.spatial ? new THREE.Vector3(0, 0, pts.shoulder.z) : pts.base;
    placeRod(this.post, new THREE.Vector3(0, 0, 0), axisTop);
    placeRod(this.offset, axisTop, pts.shoulder);
    placeRod(this.link1, pts.shoulder, pts.elbow);
    placeRod(this.link2, pts.elbow, pts.wrist);
    placeRod(this.tool, pts.wrist, pts.tool);
    this.joints[0].position.copy(pts.shoulder);
    this.joints[1].position.copy(pts.elbow);
    this.joints[2].position.copy(pts.wrist);
    this.joints[2].visible = pts.wrist.distanceTo(pts.tool) > 1e-6;
    this.tip.position.copy(pts.tool);
    // A spatial arm's plane region turns with the base.
    if (this.region && this.shape.spatial) this.region.rotation.z = this.shape.angle(t, "yaw", "yaw");
    this.tipMaterial.color.setHex(STATUS_COLORS[t.status] || STATUS_COLORS.ok);
    this.group.visible = true;
    // The commanded velocity, from the tip.
    const v = this.shape.spatial
      ? new THREE.Vector3(t.cmd_vx || 0, t.cmd_vy || 0, t.cmd_vz || 0)
      : new THREE.Vector3(t.cmd_vx || 0, 0, t.cmd_vy || 0);
    const speed = v.length();
    this.arrow.visible = speed > 1e-6;
    if (this.arrow.visible) {
      this.arrow.position.copy(pts.tool);
      this.arrow.setDirection(v.divideScalar(speed));
      const length = Math.max(0.02, speed * 0.8);
      this.arrow.setLength(length, length * 0.3, length * 0.15);
    }
  }

  draw(now) {
    const started = performance.now();
    this.dirty = false;
    if (this.telemetry) this.place(this.telemetry);
    if (this.trailChanged) {
      const position = this.trailLine.geometry.getAttribute("position");
      this.trail.forEach((p, i) => position.setXYZ(i, p.x, p.y, p.z));
      position.needsUpdate = true;
      this.trailLine.geometry.setDrawRange(0, this.trail.length);
      this.trailChanged = false;
    }
    if (this.target) {
      const w = this.target.world;
      const p = Array.isArray(w) ? this.shape.pathPoint(w) : this.shape.pathPoint(w.z === undefined ? [w.x, w.y] : [w.x, w.y, w.z]);
      this.targetMarker.position.copy(p);
      this.targetMarker.material.color.setHex(this.target.style === "refused" ? COLORS.refused : COLORS.target);
      this.targetMarker.visible = true;
    } else this.targetMarker.visible = false;
    this.renderer.render(this.scene, this.camera);
    const work = performance.now() - started;
    this.frameWorkMs.push(work);
    if (this.frameWorkMs.length > FRAME_SAMPLES) this.frameWorkMs.shift();
    this.lastFrameAt = now;
  }

  /** The page's own work per drawn frame, ms: {count, median, p95, max}. */
  frameStats() {
    const sorted = [...this.frameWorkMs].sort((a, b) => a - b);
    const at = (q) => sorted[Math.min(sorted.length - 1, Math.floor(q * sorted.length))];
    return { count: sorted.length, median: at(0.5), p95: at(0.95), max: sorted[sorted.length - 1] };
  }

  /** Screen point (CSS px, canvas-relative) of a world point (m): for tests. */
  screen(x, y, z) {
    const v = new THREE.Vector3(x, y, z).project(this.camera);
    return [((v.x + 1) / 2) * this.canvas.clientWidth, ((1 - v.y) / 2) * this.canvas.clientHeight];
  }

  /** Where the tool point is drawn (world, m) and where it is on the screen: for tests. */
  drawnTip() {
    if (!this.points) return null;
    const p = this.points.tool;
    return { world: [p.x, p.y, p.z], screen: this.screen(p.x, p.y, p.z) };
  }
}
