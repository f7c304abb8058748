// The live widget's figure (lecture12/widgets/live.py, FigureView): an <img> whose text alternative follows
// the picture, the status line as a polite ARIA live region, and the frames the kernel has sent.
//
// The kernel sends each frame it draws once, as a custom message with the PNG as a binary buffer and its
// key: the controls' positions on their grids (an index per slider, true/false per checkbox, the option's
// index per choice), the same string live.frame_key makes in Python. The page keeps those frames per widget,
// least recently shown first out, within the widget's `budget` of PNG bytes. When a control moves to a
// value whose frame is here, that frame, its alt text and its status are shown at once, with no kernel round
// trip, and the control's `set` is told so (options.served), so a slider may hold its message back during
// a drag. Otherwise the figure shows the kernel's frame (`value` names it, `alt` and `status` come with it),
// as before; a frame the page has dropped is asked for again. The element says what it holds:
// data-frames (how many) and data-frame-bytes (their PNG bytes, never above the budget for long).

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
    frames: new Map(), // key -> {url, alt, status, bytes}; Map order is the order last shown
    bytes: 0,
    controls: null,
    views: new Set(),
    asked: new Set(),
  };
  registry.set(model.get("uid"), figure);
  const repaint = (why) => figure.views.forEach((paint) => paint(why));
  figure.want = () => keyOf(figure.controls, model.get("kinds"));

  const store = (key, buffer, alt, status) => {
    const old = figure.frames.get(key);
    if (old) {
      figure.bytes -= old.bytes;
      URL.revokeObjectURL(old.url);
      figure.frames.delete(key);
    }
    const blob = new Blob([buffer], { type: "image/png" });
    figure.frames.set(key, { url: URL.createObjectURL(blob), alt, status, bytes: blob.size });
    figure.bytes += blob.size;
    evict(key);
  };
  // drop the frames shown longest ago until the rest fit the budget (never the newest or one on show)
  const evict = (newest) => {
    const keep = new Set([newest, model.get("value"), figure.want()]);
    for (const [oldest, frame] of figure.frames) {
      if (figure.bytes <= model.get("budget")) break;
      if (keep.has(oldest)) continue;
      figure.frames.delete(oldest);
      figure.bytes -= frame.bytes;
      URL.revokeObjectURL(frame.url); // an <img> showing it keeps its decoded picture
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
    for (const frame of figure.frames.values()) URL.revokeObjectURL(frame.url);
    registry.delete(model.get("uid"));
  };
}

function render({ model, el }) {
  el.classList.add("lecture12-figure");
  const image = document.createElement("img");
  image.className = "widget-image lecture12-image";
  const status = document.createElement("div");
  status.className = "lecture12-status";
  status.setAttribute("role", "status");
  status.setAttribute("aria-live", "polite");
  el.append(image, status);
  const figure = registry.get(model.get("uid"));

  // Both elements are made once and updated in place, so a screen reader announces each new status (a
  // live region that is replaced is not announced); src, alt and text are only set when they change.
  const show = (url, alt, text) => {
    if (url && image.getAttribute("src") !== url) image.src = url;
    if (image.alt !== alt) image.alt = alt;
    if (status.textContent !== text) status.textContent = text;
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
    show(frame.url, frame.alt, frame.status);
    return true;
  };
  const kernel = () => {
    if (held()) return;
    const key = model.get("value");
    const frame = figure.frames.get(key);
    if (frame) {
      waiting = null;
      show(frame.url, model.get("alt"), model.get("status"));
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
    figure.views.delete(paint);
    model.off("change:value change:alt change:status", onKernel);
  };
}

export default { initialize, render };
