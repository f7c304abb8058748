// lecture12's labelled slider (lecture12/widgets/controls.py): a native <input type="range"> with a
// visible <label>, so a screen reader says "Kd (damping), slider, 0.50" and the keyboard works as on any
// range input (arrows, PageUp/PageDown, Home/End). A log slider moves the exponent; everything the person
// hears or reads (the readout, aria-valuetext) is the value itself.

// One counter per page, not per module: anywidget may load this module once per widget.
function nextId() {
  globalThis.__lecture12Sliders = (globalThis.__lecture12Sliders || 0) + 1;
  return `lecture12-slider-${globalThis.__lecture12Sliders}`;
}

// Python format specs the controls use: ".2f", ".3g", ".1e", "d" (with an optional "+").
function format(value, spec) {
  const match = /^(\+)?(?:\.(\d+))?([dfeg%])?$/.exec(spec || "");
  if (!match || !Number.isFinite(value)) return String(value);
  const [, plus, digits, kind] = match;
  const n = digits === undefined ? 6 : Number(digits);
  let text;
  if (kind === "d") text = String(Math.round(value));
  else if (kind === "f") text = value.toFixed(n);
  else if (kind === "e") text = value.toExponential(n).replace(/e([+-])(\d)$/, "e$10$2");
  else if (kind === "%") text = `${(value * 100).toFixed(n)}%`;
  else {
    // "g": significant digits, trailing zeros dropped, as Python does
    text = String(Number(value.toPrecision(Math.max(1, n))));
  }
  return plus && value >= 0 ? `+${text}` : text;
}

function render({ model, el }) {
  const id = nextId();
  el.classList.add("lecture12-slider");
  const label = document.createElement("label");
  label.htmlFor = id;
  label.className = "lecture12-slider-label";
  const input = document.createElement("input");
  input.type = "range";
  input.id = id;
  const readout = document.createElement("span");
  readout.className = "lecture12-slider-readout";
  readout.setAttribute("aria-hidden", "true"); // the slider's aria-valuetext says it
  el.append(label, input, readout);

  const logarithmic = () => model.get("base") > 0;
  const toPosition = (value) => (logarithmic() ? Math.log(value) / Math.log(model.get("base")) : value);
  const fromPosition = (position) => {
    if (!logarithmic()) return position;
    // the same rounding as the Python side, so a value that went round trips is the same float
    return Number(Math.pow(model.get("base"), position).toPrecision(12));
  };
  const valueText = (value) => {
    const labels = model.get("labels") || [];
    const step = Math.round((toPosition(value) - model.get("min")) / (model.get("step") || 1));
    const text = labels[step] !== undefined ? labels[step] : format(value, model.get("readout_format"));
    const units = model.get("units");
    return units ? `${text} ${units}` : text;
  };

  function show() {
    const value = model.get("value");
    label.textContent = model.get("description");
    input.min = String(model.get("min"));
    input.max = String(model.get("max"));
    input.step = String(model.get("step") || "any");
    input.disabled = model.get("disabled");
    const position = String(toPosition(value));
    if (input.value !== position) input.value = position;
    input.setAttribute("aria-valuetext", valueText(value));
    readout.textContent = valueText(value);
    readout.style.display = model.get("readout") ? "" : "none";
  }

  // A value whose frame the live figure holds is painted by the page (figure.js marks the `set` as
  // served); its message to the kernel is then held back during a drag, at most one every HOLD ms, and
  // the value where the drag ends (the range input's "change": a key press, a mouse release) is sent right
  // after the animation frame that paints it (sent in the same task, it and the kernel's answer took the
  // main thread the paint waited for), so Python always ends up with the truth. Any other value is sent
  // at once, as before.
  const HOLD = 250;
  let pending = false;
  let served = false;
  let timer = null;
  let last = 0;
  function save() {
    if (timer !== null) clearTimeout(timer);
    timer = null;
    if (!pending) return;
    pending = false;
    last = performance.now();
    model.save_changes();
  }
  function saveAfterPaint() {
    if (timer !== null) clearTimeout(timer);
    timer = setTimeout(save, 100); // a hidden page paints no frame
    requestAnimationFrame(() => setTimeout(save, 0));
  }

  function send(final) {
    const value = fromPosition(Number(input.value));
    if (value !== model.get("value")) {
      const options = {};
      model.set("value", value, options);
      input.setAttribute("aria-valuetext", valueText(value));
      readout.textContent = valueText(value);
      pending = true;
      served = Boolean(options.served);
      if (!served) final = true;
    }
    if (!pending) return;
    if (final && served) saveAfterPaint();
    else if (final) save();
    else if (timer === null) timer = setTimeout(save, Math.max(0, HOLD - (performance.now() - last)));
  }

  input.addEventListener("input", () => {
    if (model.get("continuous_update")) send(false);
  });
  input.addEventListener("change", () => send(true));
  // The keys that move a range input must not also move JupyterLab's cell selection or reveal.js's slide.
  const own = new Set(["ArrowLeft", "ArrowRight", "ArrowUp", "ArrowDown", "PageUp", "PageDown", "Home", "End"]);
  input.addEventListener("keydown", (event) => {
    if (own.has(event.key)) event.stopPropagation();
  });

  const traits = [
    "value", "min", "max", "step", "description", "disabled", "readout", "readout_format", "units", "base", "labels",
  ];
  for (const name of traits) model.on(`change:${name}`, show);
  show();
  return () => {
    for (const name of traits) model.off(`change:${name}`, show);
  };
}

export default { render };
