// The live widget's figure: an <img> whose text alternative follows the picture, and the status line as a
// polite ARIA live region. Both elements are made once and updated in place, so a screen reader announces
// each new status (a live region that is replaced is not announced).
function render({ model, el }) {
  el.classList.add("lecture12-figure");
  const image = document.createElement("img");
  image.className = "widget-image lecture12-image";
  const status = document.createElement("div");
  status.className = "lecture12-status";
  status.setAttribute("role", "status");
  status.setAttribute("aria-live", "polite");
  // one handler per trait: setting src again, even to the same URL, would make the browser decode it again
  const picture = () => {
    image.src = model.get("value");
  };
  const describe = () => {
    image.alt = model.get("alt");
  };
  const say = () => {
    status.textContent = model.get("status");
  };
  describe();
  picture();
  say();
  model.on("change:alt", describe);
  model.on("change:value", picture);
  model.on("change:status", say);
  el.append(image, status);
  return () => {
    model.off("change:alt", describe);
    model.off("change:value", picture);
    model.off("change:status", say);
  };
}

export default { render };
