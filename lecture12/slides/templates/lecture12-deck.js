// Each slide's content goes in a box that is zoomed out (down to window.lecture12MinZoom) when it would not
// fit the screen; past that, the slide scrolls.
document.querySelectorAll('.reveal .slides section').forEach(function (slide) {
  if (slide.querySelector('section')) { return; }
  var box = document.createElement('div');
  box.className = 'lecture12-fit';
  while (slide.firstChild) { box.appendChild(slide.firstChild); }
  slide.appendChild(box);
  // a notes cell after a fragment lands inside it, and reveal.js would show it only on that fragment
  box.querySelectorAll('.fragment aside.notes').forEach(function (notes) { box.appendChild(notes); });
});
window.lecture12Fit = function (slide) {
  var box = slide && slide.querySelector(':scope > .lecture12-fit');
  if (!box) { return; }
  var zoom = 1;
  box.style.zoom = '';
  while (slide.scrollHeight > slide.clientHeight + 1 && zoom > window.lecture12MinZoom) {
    zoom = Math.round((zoom - 0.05) * 100) / 100;
    box.style.zoom = zoom;
  }
};
Reveal.on('ready', function (event) { lecture12Fit(event.currentSlide); });
Reveal.on('slidechanged', function (event) { lecture12Fit(event.currentSlide); });
window.addEventListener('load', function () { lecture12Fit(Reveal.getCurrentSlide()); });
