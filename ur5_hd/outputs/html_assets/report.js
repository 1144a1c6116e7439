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

  // ---- the replay (a run's page): the arm drawn on a 2D canvas ------------------------------
  // Orthographic view turned by an azimuth and an elevation; the mesh's triangles painted far
  // to near with flat shading (no WebGL: software rendering of a WebGL scene would cost
  // more than every other plot of the page).
  function setupReplay(rp) {
    var T = decode(rp.t), P = decode(rp.pos), R = decode(rp.rot), V = decode(rp.vertices);
    var D = decode(rp.desired), FL = decode(rp.flange), G = rp.geoms, owner = rp.owner;
    var faces = rp.faces, nf = faces.length / 3, nv = owner.length, K = T.length;
    var canvas = document.getElementById("replay"), ctx = canvas.getContext("2d");
    var slider = document.getElementById("replay-slider");
    var label = document.getElementById("replay-time");
    var button = document.getElementById("replay-play");
    var view = {az: -0.9, el: 0.45, zoom: 1.0, hideArm: false};
    var current = 0;
    slider.max = String(K - 1);

    function world(j) {            // the vertices' world coordinates at frame j
      var w = new Float64Array(3 * nv);
      for (var v = 0; v < nv; v++) {
        var g = owner[v], r = (j * G + g) * 9, p = (j * G + g) * 3;
        var a = V[3 * v], b = V[3 * v + 1], c = V[3 * v + 2];
        w[3 * v] = R[r] * a + R[r + 1] * b + R[r + 2] * c + P[p];
        w[3 * v + 1] = R[r + 3] * a + R[r + 4] * b + R[r + 5] * c + P[p + 1];
        w[3 * v + 2] = R[r + 6] * a + R[r + 7] * b + R[r + 8] * c + P[p + 2];
      }
      return w;
    }
    function camera() {            // rows: screen right, screen up, towards the viewer
      var ca = Math.cos(view.az), sa = Math.sin(view.az), ce = Math.cos(view.el), se = Math.sin(view.el);
      return [[-sa, ca, 0], [-ca * se, -sa * se, ce], [ca * ce, sa * ce, se]];
    }
    function draw(j) {
      var W = canvas.width, H = canvas.height, C = camera(), c0 = rp.center;
      var s = view.zoom * Math.min(W, H) / (2.1 * rp.radius);
      function project(x, y, z) {
        var dx = x - c0[0], dy = y - c0[1], dz = z - c0[2];
        return [W / 2 + s * (C[0][0] * dx + C[0][1] * dy + C[0][2] * dz),
                H / 2 - s * (C[1][0] * dx + C[1][1] * dy + C[1][2] * dz),
                C[2][0] * dx + C[2][1] * dy + C[2][2] * dz];
      }
      function polyline(A, n, colour, dash) {
        ctx.beginPath(); ctx.setLineDash(dash); ctx.strokeStyle = colour; ctx.lineWidth = 1.5;
        for (var i = 0; i < n; i++) {
          var q = project(A[3 * i], A[3 * i + 1], A[3 * i + 2]);
          if (i) ctx.lineTo(q[0], q[1]); else ctx.moveTo(q[0], q[1]);
        }
        ctx.stroke(); ctx.setLineDash([]);
      }
      ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, W, H);
      ctx.strokeStyle = "#dddddd"; ctx.lineWidth = 1;           // the floor, a 0.1 m grid
      var reach = Math.ceil(rp.radius * 10) / 10 + 0.1;
      for (var g = -reach; g <= reach + 1e-9; g += 0.1) {
        var a = project(g, -reach, 0), b = project(g, reach, 0);
        var e = project(-reach, g, 0), f = project(reach, g, 0);
        ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]);
        ctx.moveTo(e[0], e[1]); ctx.lineTo(f[0], f[1]); ctx.stroke();
      }
      [[0.2, 0, 0, "#d62728", "x"], [0, 0.2, 0, "#2ca02c", "y"], [0, 0, 0.2, "#1f77b4", "z"]]
        .forEach(function (ax) {
          var o = project(0, 0, 0), t = project(ax[0], ax[1], ax[2]);
          ctx.strokeStyle = ax[3]; ctx.lineWidth = 2; ctx.beginPath();
          ctx.moveTo(o[0], o[1]); ctx.lineTo(t[0], t[1]); ctx.stroke();
          ctx.fillStyle = ax[3]; ctx.font = "12px sans-serif"; ctx.fillText(ax[4], t[0] + 3, t[1]);
        });
      polyline(D, D.length / 3, "#000000", [6, 4]);
      polyline(FL, FL.length / 3, "#1f77b4", []);
      if (!view.hideArm) {
        var w = world(j), sp = new Float64Array(3 * nv);
        for (var v = 0; v < nv; v++) {
          var q = project(w[3 * v], w[3 * v + 1], w[3 * v + 2]);
          sp[3 * v] = q[0]; sp[3 * v + 1] = q[1]; sp[3 * v + 2] = q[2];
        }
        var order = new Array(nf);
        for (var f2 = 0; f2 < nf; f2++) order[f2] = f2;
        var depth = new Float64Array(nf);
        for (f2 = 0; f2 < nf; f2++) {
          depth[f2] = sp[3 * faces[3 * f2] + 2] + sp[3 * faces[3 * f2 + 1] + 2] + sp[3 * faces[3 * f2 + 2] + 2];
        }
        order.sort(function (x, y) { return depth[x] - depth[y]; });
        for (var n = 0; n < nf; n++) {
          var fi = order[n], i0 = faces[3 * fi], i1 = faces[3 * fi + 1], i2 = faces[3 * fi + 2];
          var ux = w[3 * i1] - w[3 * i0], uy = w[3 * i1 + 1] - w[3 * i0 + 1], uz = w[3 * i1 + 2] - w[3 * i0 + 2];
          var vx = w[3 * i2] - w[3 * i0], vy = w[3 * i2 + 1] - w[3 * i0 + 1], vz = w[3 * i2 + 2] - w[3 * i0 + 2];
          var nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
          var len = Math.sqrt(nx * nx + ny * ny + nz * nz) || 1;
          var lit = 0.45 + 0.55 * Math.abs((nx * C[2][0] + ny * C[2][1] + nz * C[2][2]) / len);
          var rgb = rp.rgb[owner[i0]];
          ctx.fillStyle = "rgb(" + Math.round(rgb[0] * lit) + "," + Math.round(rgb[1] * lit) + "," +
                          Math.round(rgb[2] * lit) + ")";
          ctx.beginPath(); ctx.moveTo(sp[3 * i0], sp[3 * i0 + 1]);
          ctx.lineTo(sp[3 * i1], sp[3 * i1 + 1]); ctx.lineTo(sp[3 * i2], sp[3 * i2 + 1]);
          ctx.closePath(); ctx.fill(); ctx.strokeStyle = ctx.fillStyle; ctx.lineWidth = 0.5; ctx.stroke();
        }
      }
    }

    var pending = null, busy = false;
    function show(j) {
      pending = j;
      if (busy) return;
      busy = true;
      requestAnimationFrame(function () {
        var k = pending, t = T[k];
        pending = null;
        current = k;
        draw(k);
        status.frame = k;
        status.frameTime = t;
        slider.value = String(k);
        label.textContent = "t = " + t.toFixed(3) + " s";
        var jobs = timed.map(function (entry) {
          var upd = {};
          entry[1].forEach(function (s) { upd["shapes[" + s + "].x0"] = t; upd["shapes[" + s + "].x1"] = t; });
          return Plotly.relayout(entry[0], upd);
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
    var drag = null;
    canvas.addEventListener("mousedown", function (e) { drag = [e.clientX, e.clientY, view.az, view.el]; });
    window.addEventListener("mouseup", function () { drag = null; });
    window.addEventListener("mousemove", function (e) {
      if (!drag) return;
      view.az = drag[2] - (e.clientX - drag[0]) * 0.01;
      view.el = Math.max(-1.5, Math.min(1.5, drag[3] + (e.clientY - drag[1]) * 0.01));
      draw(current);
    });
    canvas.addEventListener("wheel", function (e) {
      e.preventDefault();
      view.zoom *= Math.exp(-e.deltaY * 0.001);
      draw(current);
    }, {passive: false});
    draw(0);
    status.replayDrawn = true;
    return {show: show, nearest: nearest, view: view, redraw: function () { draw(current); }};
  }

  var replay = payload.replay ? setupReplay(payload.replay) : null;
  window.ur5Replay = replay;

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
