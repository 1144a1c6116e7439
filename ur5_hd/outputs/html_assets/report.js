// report.html: draws the plots of the embedded data, animates the arm's replay and moves a
// time cursor on every time-series plot with it. window.ur5Report tells a test (or a
// curious reader) how many plots there are, how many are drawn, and when the last one was.
(function () {
  "use strict";
  var payload = JSON.parse(document.getElementById("ur5-data").textContent);
  var status = window.ur5Report = {total: payload.figures.length, drawn: 0, done: false,
                                   frame: 0, errors: [], times: {}};
  window.addEventListener("error", function (e) { status.errors.push(String(e.message)); });

  function decode(spec) {
    var bin = atob(spec.bdata), bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Float32Array(bytes.buffer);
  }

  var config = {responsive: true, displaylogo: false, showLink: false,
                modeBarButtonsToRemove: ["sendDataToCloud"]};
  var timed = [];   // [div, [shape index, ...]] of the plots with a time cursor

  function addCursors(fig) {
    var lay = fig.layout, shapes = lay.shapes = lay.shapes || [], idx = [];
    Object.keys(lay).filter(function (k) { return /^xaxis\d*$/.test(k); }).forEach(function (k) {
      var sfx = k.slice(5);
      idx.push(shapes.length);
      shapes.push({type: "line", xref: "x" + sfx, yref: (lay["yaxis" + sfx] && lay["yaxis" + sfx].domain)
                     ? "y" + sfx + " domain" : "paper",
                   x0: 0, x1: 0, y0: 0, y1: 1, line: {color: "#d62728", width: 1}});
    });
    if (!idx.length) {  // a single plot without an explicit x axis entry
      idx.push(shapes.length);
      shapes.push({type: "line", xref: "x", yref: "paper", x0: 0, x1: 0, y0: 0, y1: 1,
                   line: {color: "#d62728", width: 1}});
    }
    return idx;
  }

  status.parsedMs = Math.round(performance.now());
  var drawn = payload.figures.map(function (fig) {
    var div = document.getElementById("plot-" + fig.id);
    var cursors = fig.time ? addCursors(fig) : null;
    var t0 = performance.now();
    var promise = Plotly.newPlot(div, fig.data, fig.layout, config);
    status.sync = status.sync || {};
    status.sync[fig.id] = Math.round(performance.now() - t0);
    return promise.then(function () {
      status.drawn += 1;
      status.times[fig.id] = Math.round(performance.now());
      if (cursors) timed.push([div, cursors]);
      return div;
    });
  });

  // ---- the replay (a run's page) -------------------------------------------------------------
  function setupReplay(rp) {
    var T = decode(rp.t), P = decode(rp.pos), R = decode(rp.rot);
    var V = decode(rp.vertices), G = rp.geoms, owner = rp.owner;
    var nv = owner.length, K = T.length;
    var slider = document.getElementById("replay-slider");
    var label = document.getElementById("replay-time");
    var button = document.getElementById("replay-play");
    var replayDiv = document.getElementById("plot-replay");
    slider.max = String(K - 1);

    function vertices(j) {
      var xs = new Array(nv), ys = new Array(nv), zs = new Array(nv);
      for (var v = 0; v < nv; v++) {
        var g = owner[v], r = (j * G + g) * 9, p = (j * G + g) * 3;
        var a = V[3 * v], b = V[3 * v + 1], c = V[3 * v + 2];
        xs[v] = R[r] * a + R[r + 1] * b + R[r + 2] * c + P[p];
        ys[v] = R[r + 3] * a + R[r + 4] * b + R[r + 5] * c + P[p + 1];
        zs[v] = R[r + 6] * a + R[r + 7] * b + R[r + 8] * c + P[p + 2];
      }
      return [xs, ys, zs];
    }

    var pending = null, busy = false;
    function show(j) {
      pending = j;
      if (busy) return;
      busy = true;
      requestAnimationFrame(function () {
        var k = pending, xyz = vertices(k), t = T[k];
        pending = null;
        status.frame = k;
        status.frameTime = t;
        slider.value = String(k);
        label.textContent = "t = " + t.toFixed(3) + " s";
        var jobs = [Plotly.restyle(replayDiv, {x: [xyz[0]], y: [xyz[1]], z: [xyz[2]]}, [0])];
        timed.forEach(function (entry) {
          var upd = {};
          entry[1].forEach(function (s) { upd["shapes[" + s + "].x0"] = t; upd["shapes[" + s + "].x1"] = t; });
          jobs.push(Plotly.relayout(entry[0], upd));
        });
        Promise.all(jobs).then(function () {
          busy = false;
          status.shown = k;
          if (pending !== null) show(pending);
        });
      });
    }

    function nearest(t) {
      var lo = 0, hi = K - 1;
      while (hi - lo > 1) { var mid = (lo + hi) >> 1; if (T[mid] < t) lo = mid; else hi = mid; }
      return (t - T[lo] < T[hi] - t) ? lo : hi;
    }

    var playing = false, start = 0, t0 = 0;
    function tick(now) {
      if (!playing) return;
      var t = t0 + (now - start) / 1000;
      if (t >= T[K - 1]) { playing = false; button.textContent = "play"; show(K - 1); return; }
      show(nearest(t));
      requestAnimationFrame(tick);
    }
    button.addEventListener("click", function () {
      playing = !playing;
      button.textContent = playing ? "pause" : "play";
      if (playing) {
        var k = Number(slider.value);
        t0 = k >= K - 1 ? T[0] : T[k];
        start = performance.now();
        requestAnimationFrame(tick);
      }
    });
    slider.addEventListener("input", function () { playing = false; button.textContent = "play";
                                                   show(Number(slider.value)); });
    return {show: show, nearest: nearest};
  }

  var replay = payload.replay ? setupReplay(payload.replay) : null;

  Promise.all(drawn).then(function (divs) {
    divs.forEach(function (div) {
      if (replay && timed.some(function (e) { return e[0] === div; })) {
        div.on("plotly_click", function (ev) {
          if (ev.points && ev.points.length) replay.show(replay.nearest(Number(ev.points[0].x)));
        });
      }
      div.on("plotly_click", function (ev) {   // a sweep's point: go to its row
        var p = ev.points && ev.points[0];
        if (p && p.customdata !== undefined && !p.data.type.endsWith("3d")) {
          var row = document.getElementById("run-" + p.customdata);
          if (row) { row.scrollIntoView(); row.classList.add("picked"); }
        }
      });
    });
    status.done = true;
    status.lastDrawnMs = performance.now();
    document.body.setAttribute("data-ready", "1");
  }, function (err) { status.errors.push(String(err)); });
})();
