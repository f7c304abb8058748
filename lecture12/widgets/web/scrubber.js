// The deck's scrubber: a range input over precomputed frames. `root` is the scrubber's <div>; its JSON
// holds, per frame, the image (src), its text alternative (alt), the caption and the slider's spoken value.
var data = JSON.parse(root.querySelector("script[type='application/json']").textContent);
var image = root.querySelector("img");
var caption = root.querySelector(".caption");
var input = root.querySelector("input");
input.addEventListener("input", function () {
  var i = +input.value;
  image.src = data.src[i];
  image.alt = data.alt[i];
  caption.textContent = data.caption[i];
  input.setAttribute("aria-valuetext", data.valuetext[i]);
});
// the arrow keys move the scrubber, not the deck
input.addEventListener("keydown", function (event) { event.stopPropagation(); });
