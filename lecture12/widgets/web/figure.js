// The live widget's figure (lecture12/widgets/figure.py, FigureView): a picture whose text alternative follows
// it, the status line as a polite ARIA live region, and the frames the kernel has sent.
//
// The kernel sends each frame it draws once, as a custom message with the PNG as a binary buffer and its
// key: the controls' positions on their grids (an index per slider, true/false per checkbox, the option's
// index per choice), the same string widgets/figure.py frame_key makes in Python. The page keeps those
// frames per widget, least recently shown first out, within the widget's `budget` of PNG bytes. When a control moves to a
// value whose frame is here, that frame, its alt text and its status are shown at once, with no kernel round
// trip, and the control's `set` is told so (options.served), so a slider may hold its message back during
// a drag. Otherwise the figure shows the kernel's frame (`value` names it, `alt` and `status` come with it),
// as before; a frame the page has dropped is asked for again. The element says what it holds:
// data-frames (how many), data-frame-bytes (their PNG bytes, never above the budget for long) and
// data-decoded (how many are also held decoded, at most DECODED).
//
// The picture is a <canvas> with role="img" and the alt text as its aria-label; data-shown names the frame
// it shows. The held frames nearest the one shown (DECODED of them, nearest in steps of the controls) are
// also kept decoded, as ImageBitmaps, so showing one is a copy of pixels in the task of the key press and
// the next animation frame paints it; the others are decoded when they are shown. (An <img> given a new
// src is decoded again, and in Chromium its decode waits for a commit: one frame later, often two.)

// pictures kept decoded per widget: the one shown and seven steps to each side along one control; a
// course figure's picture (720 x 300 pixels) is 0.8 MiB decoded, 12 MiB for the fifteen
const DECODED = 15;

// a key's positions (null for a frame the kernel drew off the grids: "off-grid 3")
function partsOf(key) {
  try {
    const parts = JSON.parse(key);
    return Array.isArray(parts) ? parts : null;
  } catch {
    return null;
  }
}

// how many steps of the controls apart two keys' positions are (an unequal checkbox or choice counts one)
function distance(a, b) {
  if (!a || !b || a.length !== b.length) return Infinity;
  let steps = 0;
  for (let i = 0; i < a.length; i++) {
    if (typeof a[i] === "number" && typeof b[i] === "number") steps += Math.abs(a[i] - b[i]);
    else if (a[i] !== b[i]) steps += 1;
  }
  return steps;
}

const registry = (globalThis.__lecture12Figures = globalThis.__lecture12Figures || new Map());

// The key of the controls' current values, or null if one is off its grid (then only the kernel knows).
function keyOf(controls, kinds) {
  if (!controls || !kinds.length || controls.length !== kinds.length) return null;
  const parts = [];
  for (let i = 0; i < controls.length; i++) {
    const control = controls[i];
    if (kinds[i] === "range") {
      const value = control.get("value");
      const base = control.get("base");
      const position = base ? Math.log(value) / Math.log(base) : value;
      const min = control.get("min");
      const step = control.get("step");
      const index = Math.round((position - min) / step);
      if (Math.abs(position - (min + index * step)) <= 1e-6 * step) parts.push(index);
      else if (Math.abs(position - control.get("max")) <= 1e-6 * step) parts.push("max");
      else return null;
    } else if (kinds[i] === "bool") parts.push(Boolean(control.get("value")));
    else if (kinds[i] === "choice") parts.push(control.get("index"));
    else return null;
  }
  return JSON.stringify(parts);
}

function initialize({ model }) {
  const figure = {
    frames: new Map(), // key -> {blob, alt, status, bytes, parts, bitmap, decoding}; Map order: last shown
    bytes: 0,
    controls: null,
    views: new Set(),
    asked: new Set(),
    center: null, // the key last asked to be shown: the decoded frames are its neighbours
    showing: new Map(), // frame -> how many views show it or wait to: never released
  };
  registry.set(model.get("uid"), figure);
  const repaint = (why) => figure.views.forEach((paint) => paint(why));
  figure.want = () => keyOf(figure.controls, model.get("kinds"));

  figure.pin = (frame) => figure.showing.set(frame, (figure.showing.get(frame) || 0) + 1);
  figure.unpin = (frame) => {
    const views = (figure.showing.get(frame) || 0) - 1;
    if (views > 0) figure.showing.set(frame, views);
    else figure.showing.delete(frame);
  };
  const release = (frame) => {
    if (frame.bitmap) frame.bitmap.close();
    frame.bitmap = null;
    frame.decoding = null;
  };
  // a frame's pixels: a promise of its ImageBitmap (null if the frame was released meanwhile)
  figure.decode = (frame) => {
    if (frame.bitmap) return Promise.resolve(frame.bitmap);
    if (!frame.decoding) {
      const decoding = createImageBitmap(frame.blob).then(
        (bitmap) => {
          if (frame.decoding === decoding) return (frame.bitmap = bitmap);
          bitmap.close();
          return null;
        },
        (error) => {
          console.error("lecture12: a frame could not be decoded", error);
          return null;
        },
      );
      frame.decoding = decoding;
    }
    return frame.decoding;
  };
  // keep the DECODED frames nearest the one shown decoded, in the background, and no others
  let settling = false;
  const settle = () => {
    settling = false;
    const center = figure.center === null ? null : partsOf(figure.center);
    const ranked = [...figure.frames.values()].map((frame) => [distance(frame.parts, center), frame]);
    ranked.sort((a, b) => a[0] - b[0]);
    ranked.forEach(([, frame], i) => {
      if (i < DECODED) figure.decode(frame);
      else if (!figure.showing.has(frame)) release(frame);
    });
  };
  figure.settle = () => {
    if (settling) return;
    settling = true;
    setTimeout(settle, 0);
  };
  const store = (key, buffer, alt, status) => {
    const old = figure.frames.get(key);
    if (old) {
      figure.bytes -= old.bytes;
      release(old);
      figure.frames.delete(key);
    }
    const blob = new Blob([buffer], { type: "image/png" });
    const frame = { blob, alt, status, bytes: blob.size, parts: partsOf(key), bitmap: null, decoding: null };
    figure.frames.set(key, frame);
    figure.bytes += blob.size;
    evict(key);
    figure.settle();
  };
  // drop the frames shown longest ago until the rest fit the budget (never the newest or one on show)
  const evict = (newest) => {
    const keep = new Set([newest, model.get("value"), figure.want()]);
    for (const [oldest, frame] of figure.frames) {
      if (figure.bytes <= model.get("budget")) break;
      if (keep.has(oldest) || figure.showing.has(frame)) continue;
      figure.frames.delete(oldest);
      figure.bytes -= frame.bytes;
      release(frame);
    }
  };
  const onBudget = () => {
    evict(null);
    repaint("frame");
  };
  model.on("change:budget", onBudget);
  const onMessage = (message, buffers) => {
    if (!message || message.frame === undefined || !buffers || !buffers.length) return;
    store(message.frame, buffers[0], message.alt, message.status);
    figure.asked.delete(message.frame);
    repaint("frame");
  };
  model.on("msg:custom", onMessage);

  // a control moved (in this page or from Python): its frame, if held, is shown in the same task
  const onControl = (control, value, options) => {
    const frame = figure.frames.get(figure.want());
    if (frame && options && typeof options === "object") options.served = true;
    repaint("control");
  };
  const manager = model.widget_manager;
  const ids = (model.get("controls") || []).map((ref) => String(ref).replace(/^IPY_MODEL_/, ""));
  Promise.all(ids.map((id) => manager.get_model(id))).then((controls) => {
    if (!registry.has(model.get("uid"))) return;
    figure.controls = controls;
    for (const control of controls) control.on("change:value change:index", onControl);
    repaint("control");
  });

  return () => {
    model.off("msg:custom", onMessage);
    model.off("change:budget", onBudget);
    if (figure.controls) for (const control of figure.controls) control.off("change:value change:index", onControl);
    for (const frame of figure.frames.values()) release(frame);
    registry.delete(model.get("uid"));
  };
}

function render({ model, el }) {
  el.classList.add("lecture12-figure");
  const image = document.createElement("canvas");
  image.className = "widget-image lecture12-image";
  image.setAttribute("role", "img");
  image.width = 0;
  image.height = 0;
  const status = document.createElement("div");
  status.className = "lecture12-status";
  status.setAttribute("role", "status");
  status.setAttribute("aria-live", "polite");
  // until its pixels are decoded (a few milliseconds), the picture is described as the kernel has it
  image.setAttribute("aria-label", model.get("alt") || "The figure, being drawn");
  status.textContent = model.get("status") || "";
  el.append(image, status);
  const figure = registry.get(model.get("uid"));
  const context = image.getContext("2d");

  // Both elements are made once and updated in place, so a screen reader announces each new status (a
  // live region that is replaced is not announced); pixels, label and text change together, and only
  // when they change. A frame not decoded yet is shown once it is, unless another was asked for meanwhile.
  let drawn = null; // the frame on the canvas
  let asked = null; // the frame last asked to be shown (drawn, or being decoded)
  const draw = (key, frame, bitmap, alt, text) => {
    if (drawn !== frame) {
      if (image.width !== bitmap.width) image.width = bitmap.width;
      if (image.height !== bitmap.height) image.height = bitmap.height;
      context.clearRect(0, 0, image.width, image.height);
      context.drawImage(bitmap, 0, 0);
      if (drawn) figure.unpin(drawn);
      figure.pin(frame);
      drawn = frame;
    }
    if (image.getAttribute("aria-label") !== alt) image.setAttribute("aria-label", alt);
    if (status.textContent !== text) status.textContent = text;
    if (image.dataset.shown !== key) image.dataset.shown = key;
  };
  const show = (key, frame, alt, text) => {
    if (asked) figure.unpin(asked);
    asked = frame;
    figure.pin(frame);
    figure.center = key;
    if (frame.bitmap) draw(key, frame, frame.bitmap, alt, text);
    else
      figure.decode(frame).then((bitmap) => {
        if (asked === frame && bitmap) draw(key, frame, bitmap, alt, text);
      });
    figure.settle();
  };
  // What to show: the frame of the controls' values if the page holds it; else, when the kernel says
  // what it shows (or its frame arrives), the kernel's frame; a control moved to a value the page has no
  // frame for leaves the picture as it is until the kernel answers.
  let waiting = null; // the kernel's key whose frame has not arrived yet
  const held = () => {
    const want = figure.want();
    const frame = want === null ? undefined : figure.frames.get(want);
    if (!frame) return false;
    figure.frames.delete(want); // shown last: dropped last
    figure.frames.set(want, frame);
    show(want, frame, frame.alt, frame.status);
    return true;
  };
  const kernel = () => {
    if (held()) return;
    const key = model.get("value");
    const frame = figure.frames.get(key);
    if (frame) {
      waiting = null;
      show(key, frame, model.get("alt"), model.get("status"));
    } else if (key) {
      waiting = key;
      if (!figure.asked.has(key)) {
        figure.asked.add(key);
        model.send({ want: key });
      }
    }
  };
  const paint = (why) => {
    // what the page holds for this widget, readable on the element (data-frames, data-frame-bytes)
    el.dataset.frames = String(figure.frames.size);
    el.dataset.frameBytes = String(figure.bytes);
    el.dataset.decoded = String([...figure.frames.values()].filter((frame) => frame.bitmap).length);
    if (why === "control") held();
    else if (why === "frame") {
      if (!held() && waiting !== null) kernel();
    } else kernel();
  };
  const onKernel = () => paint("kernel");
  figure.views.add(paint);
  model.on("change:value change:alt change:status", onKernel);
  paint("kernel");
  if (!figure.opened) {
    figure.opened = true;
    model.send({ opened: true }); // the kernel renders the neighbours ahead, in its idle time
  }
  return () => {
    if (drawn) figure.unpin(drawn);
    if (asked) figure.unpin(asked);
    figure.views.delete(paint);
    model.off("change:value change:alt change:status", onKernel);
  };
}

export default { initialize, render };
