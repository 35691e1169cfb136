// The page's drawings: the flat one (view.js: a planar arm's plane, with the
// reachable region) and the 3D one (view3d.js, loaded when first shown: three.js is
// large, and a planar page that never shows 3D never loads it). Everything that draws
// on the workspace talks to this group, which passes it on to both; pointer tools
// (hold-to-go, click-to-go) work on the flat drawing only.

export class Views {
  constructor(flat) {
    this.flat = flat; // a WorkspaceView, or null (a spatial arm has none)
    this.deep = null; // a WorkspaceView3D once loaded
    this.telemetry = null;
    this.overlays = {};
    this.target = null;
  }

  /** Attach the 3D view and bring it up to date. */
  attach(deep) {
    this.deep = deep;
    for (const [name, overlay] of Object.entries(this.overlays)) deep.setOverlay(name, overlay);
    if (this.target) deep.setTarget(...this.target);
    if (this.telemetry) deep.update(this.telemetry);
  }

  update(telemetry) {
    this.telemetry = telemetry;
    if (this.flat) this.flat.update(telemetry);
    if (this.deep) this.deep.update(telemetry);
  }

  clearTrail() {
    if (this.flat) this.flat.clearTrail();
    if (this.deep) this.deep.clearTrail();
  }

  setTarget(world, style = "hold") {
    this.target = world ? [world, style] : null;
    if (this.flat) this.flat.setTarget(world, style);
    if (this.deep) this.deep.setTarget(world, style);
  }

  setOverlay(name, overlay) {
    if (overlay) this.overlays[name] = overlay;
    else delete this.overlays[name];
    if (this.flat) this.flat.setOverlay(name, overlay);
    if (this.deep) this.deep.setOverlay(name, overlay);
  }

  onPointer(listener) {
    if (this.flat) this.flat.onPointer(listener);
  }
}
