// The quiz's announcer (lecture12/quiz.py, Announcer): a visually hidden, polite ARIA live region whose
// text is the latest verdict or score, so a screen reader reads each one out.
function render({ model, el }) {
  el.setAttribute("role", "status");
  el.setAttribute("aria-live", "polite");
  el.classList.add("lecture12-sr-only");
  const show = () => {
    el.textContent = model.get("message");
  };
  model.on("change:message", show);
  show();
  return () => model.off("change:message", show);
}

export default { render };
