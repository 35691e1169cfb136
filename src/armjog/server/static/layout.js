// The first screen of a phone. There STOP is pinned over the bottom of the screen
// (style.css), so it would cover whatever control the page's first screen has behind
// it. `fitFirstScreen` keeps that band free: the drawing gives up height (down to
// MIN_STAGE_PX, and the flat one to MIN_FLAT_SHARE of its width) until the drive controls (the joystick and the speed; on a spatial arm the
// z and pitch sliders too, or where they cannot fit, the joystick row alone) end above
// STOP, and the first control row that would still reach under STOP starts below the
// screen instead. Scrolled to, a control stays clear of STOP as well: the page's scroll
// padding on phones is STOP's band (style.css). On wide screens STOP is in the flow and
// nothing is changed.

/** Room kept between the controls and STOP, CSS px. */
const GAP_PX = 8;
/** The drawing keeps at least this much of its height: the larger of the two, CSS px. */
const MIN_STAGE_PX = 180;
const MIN_STAGE_FRACTION = 0.3;
/** The flat drawing, as wide as the screen at the style sheet's height, keeps at least
 * this share of its width (the 3D view fills any shape). */
const MIN_FLAT_SHARE = 0.85;

function shown(el) {
  return el !== null && !el.hidden && el.getClientRects().length > 0 && getComputedStyle(el).position !== "absolute";
}

/** Fit the page's first screen around the pinned STOP (see above); `flat`: the page has
 * the flat drawing (a planar arm's). */
export function fitFirstScreen({ flat = true } = {}) {
  const stop = document.getElementById("stop");
  const stage = document.querySelector(".stage");
  const rows = [...document.querySelectorAll(".controls > *"), document.querySelector(".panels")].filter(
    (el) => el !== stop,
  );
  // Start from the style sheet's layout.
  for (const row of [...rows, document.querySelector(".controls")]) row.style.marginTop = "";
  stage.style.removeProperty("--fit-height");
  if (getComputedStyle(stop).position !== "fixed") return;
  const room = stop.getBoundingClientRect().top - GAP_PX; // STOP is fixed: the same at any scroll
  const y = window.scrollY;
  const top = (el) => el.getBoundingClientRect().top + y; // on the page, as at scroll 0
  const bottom = (el) => el.getBoundingClientRect().bottom + y;

  const drive = document.querySelector(".controls .drive-row");
  const axes = document.getElementById("axis-row");
  const height = stage.getBoundingClientRect().height;
  let least = Math.max(MIN_STAGE_PX, MIN_STAGE_FRACTION * window.innerHeight);
  if (flat) {
    // The flat drawing's width follows its height (less the toggle's and the legend's room).
    const pad = parseFloat(stage.style.getPropertyValue("--pad-y")) || 0;
    least = Math.max(least, pad + MIN_FLAT_SHARE * (height - pad));
  }
  for (const last of [axes, drive].filter(shown)) {
    const over = bottom(last) - room;
    if (over <= 0) break; // it fits already
    if (height - over >= least) {
      stage.style.setProperty("--fit-height", `${Math.floor(height - over)}px`);
      break;
    }
  }
  // The first row still reaching under STOP starts below the screen (with its card,
  // where it is the card's first).
  const controls = document.querySelector(".controls");
  const live = rows.filter(shown);
  for (const row of live) {
    if (bottom(row) <= room) continue;
    const first = row === live.find((r) => r.parentElement === controls);
    const moved = first ? controls : row;
    const push = window.innerHeight + GAP_PX - top(moved);
    if (push > 0) moved.style.marginTop = `${parseFloat(getComputedStyle(moved).marginTop) + push}px`;
    break;
  }
}

/** Fit now, and again when the screen's width changes, its height by more than a
 * browser's toolbar (a phone turned; not the toolbar hiding while scrolling), or the
 * header's height (a watcher's header is taller). */
export function keepFirstScreenFitted(options = {}) {
  let size = [window.innerWidth, window.innerHeight];
  let pending = false;
  const fit = () => {
    if (pending) return;
    pending = true;
    requestAnimationFrame(() => {
      pending = false;
      fitFirstScreen(options);
    });
  };
  window.addEventListener("resize", () => {
    const [w, h] = [window.innerWidth, window.innerHeight];
    if (w === size[0] && Math.abs(h - size[1]) <= 100) return;
    size = [w, h];
    fit();
  });
  new ResizeObserver(fit).observe(document.querySelector("header.bar"));
  fit();
}
