// The deck's scrubber: the live widget's own front end (slider.js and figure.js, as anywidget runs them in
// JupyterLab) fed with a full precomputed sweep instead of a kernel. `root` is the scrubber's <div>. Its
// JSON holds the slider's state, the figure's, every frame (the PNG, its text alternative and its status
// line, under the key figure.js gives the slider's step) and the two modules, imported from data: URLs, so
// the deck needs no server and no network. Every frame is on the page before the first paint, so each
// step of the slider is painted by the page, as a visited value is in the live widget.
var data = JSON.parse(root.querySelector("script[type='application/json']").textContent);

// A widget model as anywidget hands one to a component: get, set, on, off, save_changes, send. With no
// kernel behind it, save_changes and send go nowhere.
function Model(state, manager) {
  var handlers = {};
  var each = function (events, fn) {
    events.split(" ").forEach(function (event) {
      if (event) fn(event);
    });
  };
  var model = {
    widget_manager: manager,
    get: function (name) {
      return state[name];
    },
    set: function (name, value, options) {
      if (state[name] === value) return;
      state[name] = value;
      model.emit("change:" + name, model, value, options || {});
    },
    on: function (events, handler) {
      each(events, function (event) {
        (handlers[event] = handlers[event] || []).push(handler);
      });
    },
    off: function (events, handler) {
      each(events, function (event) {
        handlers[event] = (handlers[event] || []).filter(function (h) {
          return h !== handler;
        });
      });
    },
    emit: function (event) {
      var args = Array.prototype.slice.call(arguments, 1);
      (handlers[event] || []).slice().forEach(function (handler) {
        handler.apply(null, args);
      });
    },
    save_changes: function () {},
    send: function () {},
  };
  return model;
}

function bytesOf(url) {
  var raw = atob(url.slice(url.indexOf(",") + 1));
  var out = new Uint8Array(raw.length);
  for (var i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);
  return out.buffer;
}

var models = {};
var manager = {
  get_model: function (id) {
    return Promise.resolve(models[id]);
  },
};
models.slider = Model(data.slider, manager);
var figure = Model(Object.assign({ controls: ["IPY_MODEL_slider"] }, data.figure), manager);
var load = function (source) {
  return import("data:text/javascript;base64," + source);
};

Promise.all([load(data.modules.slider), load(data.modules.figure)]).then(function (loaded) {
  var slider = loaded[0].default;
  var view = loaded[1].default;
  var controls = document.createElement("div");
  var picture = document.createElement("div");
  controls.className = "lecture12-scrubber-controls";
  root.append(controls, picture);
  view.initialize({ model: figure });
  data.src.forEach(function (src, i) {
    figure.emit("msg:custom", { frame: data.keys[i], alt: data.alt[i], status: data.caption[i] }, [bytesOf(src)]);
  });
  slider.render({ model: models.slider, el: controls.appendChild(document.createElement("div")) });
  view.render({ model: figure, el: picture });
  root.dataset.ready = "true";
});
