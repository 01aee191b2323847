// rrs3 3-D viewer: a small perspective renderer on a 2-D canvas, no library, no network.
// Data (lengths m, angles deg, torques N m): a frame is
// [t, O7x, O7y, O7z, psi_x, psi_y, psi_z, theta1..3, phi1..3, tau1..3].
(function () {
  "use strict";
  var root = document.getElementById("rrs3-viewer");
  if (!root) { return; }
  var D = JSON.parse(root.querySelector("script.rrs3-data").textContent);
  var canvas = root.querySelector("canvas");
  var ctx = canvas.getContext("2d");
  var setSel = root.querySelector("select.set");
  var memberSel = root.querySelector("select.member");
  var slider = root.querySelector("input.time");
  var playBtn = root.querySelector("button.play");
  var clock = root.querySelector(".clock");
  var readout = root.querySelector("pre.readout");
  var M = D.model;
  var RAD = Math.PI / 180;
  var radial = M.alpha.map(function (a) { return [Math.cos(a * RAD), Math.sin(a * RAD), 0]; });
  var base = radial.map(function (r) { return [M.b * r[0], M.b * r[1], 0]; });

  function add(a, b) { return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]; }
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function scale(a, s) { return [a[0] * s, a[1] * s, a[2] * s]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function cross(a, b) {
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  }
  function norm(a) { return Math.sqrt(dot(a, a)); }
  function unit(a) { return scale(a, 1 / norm(a)); }
  function matvec(R, v) {
    return [dot(R[0], v), dot(R[1], v), dot(R[2], v)];
  }
  function matmul(A, B) {
    var C = [[0, 0, 0], [0, 0, 0], [0, 0, 0]];
    for (var i = 0; i < 3; i++) {
      for (var j = 0; j < 3; j++) {
        C[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
      }
    }
    return C;
  }
  // R = X(psi_x) Y(psi_y) Z(psi_z), angles in degrees.
  function rotation(px, py, pz) {
    var a = px * RAD, b = py * RAD, c = pz * RAD;
    var X = [[1, 0, 0], [0, Math.cos(a), -Math.sin(a)], [0, Math.sin(a), Math.cos(a)]];
    var Y = [[Math.cos(b), 0, Math.sin(b)], [0, 1, 0], [-Math.sin(b), 0, Math.cos(b)]];
    var Z = [[Math.cos(c), -Math.sin(c), 0], [Math.sin(c), Math.cos(c), 0], [0, 0, 1]];
    return matmul(matmul(X, Y), Z);
  }

  // The points of a frame: base joints A, elbows E, leg-side spheres SL (from theta, phi),
  // platform spheres SP (from the pose), the centre O7 and the rotation R.
  function geometry(f) {
    var o7 = [f[1], f[2], f[3]];
    var R = rotation(f[4], f[5], f[6]);
    var E = [], SL = [], SP = [];
    for (var i = 0; i < 3; i++) {
      var th = f[7 + i] * RAD, ph = f[10 + i] * RAD, r = radial[i];
      var e = add(base[i], add(scale(r, M.l1 * Math.cos(th)), [0, 0, -M.l1 * Math.sin(th)]));
      E.push(e);
      SL.push(add(e, add(scale(r, M.l2 * Math.cos(ph)), [0, 0, -M.l2 * Math.sin(ph)])));
      SP.push(add(o7, matvec(R, scale(r, M.p))));
    }
    return { A: base, E: E, SL: SL, SP: SP, O7: o7, R: R };
  }

  // The largest |SL - SP| over every frame of every set (m): zero when the drawing formulas
  // agree with the analysis.
  function closureError() {
    var worst = 0;
    [D.motion.frames, D.working.frames, D.assembly.frames].forEach(function (frames) {
      frames.forEach(function (f) {
        var g = geometry(f);
        for (var i = 0; i < 3; i++) { worst = Math.max(worst, norm(sub(g.SL[i], g.SP[i]))); }
      });
    });
    return worst;
  }

  // Camera: an orbit about a target point.
  var zTop = 0;
  D.motion.frames.forEach(function (f) { zTop = Math.max(zTop, f[3]); });
  var reach = Math.max(M.b, M.p) + M.l1 + M.l2;
  zTop = Math.max(zTop, 0.5 * reach);
  var target = [0, 0, 0.45 * zTop];
  var view0 = { yaw: -35, pitch: 18, dist: 2.6 * Math.max(zTop, M.b + M.l1) };
  var view = { yaw: view0.yaw, pitch: view0.pitch, dist: view0.dist };
  var cam = null;

  function setCamera() {
    var y = view.yaw * RAD, p = view.pitch * RAD;
    var eye = add(target, scale([Math.cos(p) * Math.cos(y), Math.cos(p) * Math.sin(y), Math.sin(p)], view.dist));
    var fwd = unit(sub(target, eye));
    var right = unit(cross(fwd, [0, 0, 1]));
    var up = cross(right, fwd);
    cam = { eye: eye, fwd: fwd, right: right, up: up, f: 1.35 * canvas.height };
  }

  function project(P) {
    var v = sub(P, cam.eye);
    var z = Math.max(dot(v, cam.fwd), 1e-3);
    return {
      x: canvas.width / 2 + cam.f * dot(v, cam.right) / z,
      y: canvas.height / 2 - cam.f * dot(v, cam.up) / z,
      z: z
    };
  }

  var items = [];
  function line(a, b, colour, width) {
    var pa = project(a), pb = project(b);
    items.push({ d: (pa.z + pb.z) / 2, draw: function () {
      ctx.strokeStyle = colour; ctx.lineWidth = width; ctx.lineCap = "round";
      ctx.beginPath(); ctx.moveTo(pa.x, pa.y); ctx.lineTo(pb.x, pb.y); ctx.stroke();
    } });
  }
  function polygon(points, fill, stroke, depthBias) {
    var pp = points.map(project);
    var d = pp.reduce(function (s, p) { return s + p.z; }, 0) / pp.length + (depthBias || 0);
    items.push({ d: d, draw: function () {
      ctx.beginPath();
      pp.forEach(function (p, k) { if (k === 0) { ctx.moveTo(p.x, p.y); } else { ctx.lineTo(p.x, p.y); } });
      ctx.closePath();
      if (fill) { ctx.fillStyle = fill; ctx.fill(); }
      if (stroke) { ctx.strokeStyle = stroke; ctx.lineWidth = 1.5; ctx.stroke(); }
    } });
  }
  function joint(P, colour, radius) {
    var p = project(P);
    var r = Math.max(2, radius * cam.f / p.z);
    items.push({ d: p.z - 1e-4, draw: function () {
      ctx.fillStyle = colour; ctx.strokeStyle = "#222"; ctx.lineWidth = 1;
      ctx.beginPath(); ctx.arc(p.x, p.y, r, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
    } });
  }
  function label(P, text, colour) {
    var p = project(P);
    items.push({ d: -1, draw: function () {
      ctx.fillStyle = colour; ctx.font = "15px sans-serif"; ctx.fillText(text, p.x + 5, p.y - 5);
    } });
  }

  var state = { set: "motion", index: 0 };
  var playing = null;

  function currentFrame() {
    var set = D[state.set];
    return set.frames[Math.min(state.index, set.frames.length - 1)];
  }

  function draw() {
    setCamera();
    items = [];
    var f = currentFrame();
    var g = geometry(f);
    // Floor disc, base triangle and the base frame's axes.
    var disc = [];
    var rFloor = 1.1 * (M.b + M.l1);
    for (var k = 0; k < 48; k++) {
      var a = 2 * Math.PI * k / 48;
      disc.push([rFloor * Math.cos(a), rFloor * Math.sin(a), 0]);
    }
    polygon(disc, "#f1f3f5", "#dde1e5", 1e3);
    polygon(g.A, "#c9ced6", "#8a929c", 5e2);
    var ax = 0.35 * M.b;
    line([0, 0, 0], [ax, 0, 0], "#d33", 2);
    line([0, 0, 0], [0, ax, 0], "#2a2", 2);
    line([0, 0, 0], [0, 0, ax], "#33d", 2);
    label([ax, 0, 0], "x", "#d33");
    label([0, ax, 0], "y", "#2a2");
    label([0, 0, ax], "z", "#33d");
    // The platform centre's path over the trajectory.
    if (state.set === "motion") {
      var fr = D.motion.frames;
      for (var j = 1; j < fr.length; j++) {
        line([fr[j - 1][1], fr[j - 1][2], fr[j - 1][3]], [fr[j][1], fr[j][2], fr[j][3]], "#b8bcc2", 1.2);
      }
    }
    // Legs.
    var linkWidth = Math.max(3, 0.03 * cam.f * M.b / view.dist);
    for (var i = 0; i < 3; i++) {
      line(g.A[i], g.E[i], "#1f5fa8", linkWidth);
      line(g.E[i], g.SP[i], "#e07b16", linkWidth);
      var axis = [-radial[i][1], radial[i][0], 0];
      line(add(g.A[i], scale(axis, -0.12 * M.b)), add(g.A[i], scale(axis, 0.12 * M.b)), "#444", linkWidth * 1.6);
      joint(g.A[i], "#555", 0.035 * M.b);
      joint(g.E[i], "#fff", 0.03 * M.b);
      joint(g.SP[i], "#2a9d4b", 0.03 * M.b);
      label(g.A[i], String(i + 1), "#333");
    }
    // Platform and its frame.
    polygon(g.SP, "rgba(42,157,75,0.45)", "#1d6e35", 0);
    var u = 0.6 * M.p;
    var cols = [[g.R[0][0], g.R[1][0], g.R[2][0]], [g.R[0][1], g.R[1][1], g.R[2][1]], [g.R[0][2], g.R[1][2], g.R[2][2]]];
    ["#d33", "#2a2", "#33d"].forEach(function (c, k) { line(g.O7, add(g.O7, scale(cols[k], u)), c, 2.5); });
    joint(g.O7, "#222", 0.015 * M.b);

    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    items.sort(function (p, q) { return q.d - p.d; });
    items.forEach(function (it) { it.draw(); });
    showReadout(f);
  }

  function fmt(v, digits, width) {
    var s = (Math.abs(v) < 0.5 * Math.pow(10, -digits) ? 0 : v).toFixed(digits);
    while (s.length < width) { s = " " + s; }
    return s;
  }
  function triple(f, k, digits, width) {
    return "(" + [0, 1, 2].map(function (j) { return fmt(f[k + j], digits, width); }).join(", ") + ")";
  }

  function showReadout(f) {
    var lines = [];
    var set = D[state.set];
    if (state.set === "motion") {
      var fr = set.frames;
      lines.push(set.title);
      lines.push("t = " + f[0].toFixed(3) + " s of " + fr[fr.length - 1][0].toFixed(3) + " s   (frame " +
        (state.index + 1) + " of " + fr.length + ", " + set.rate + " frames per s)");
      clock.textContent = "t = " + f[0].toFixed(2) + " s";
    } else {
      lines.push(set.title + ": " + set.labels[state.index] + "   (" + (state.index + 1) + " of " + set.labels.length + ")");
      clock.textContent = "";
    }
    lines.push("O7 = " + triple(f, 1, 5, 9) + " m        psi = " + triple(f, 4, 3, 8) + " deg");
    lines.push("theta = " + triple(f, 7, 3, 8) + " deg   phi = " + triple(f, 10, 3, 8) + " deg");
    if (f[13] === null) {
      lines.push("tau = (not available: singular)");
    } else {
      lines.push("tau = " + triple(f, 13, 1, 8) + " N m   " +
        (state.set === "motion" ? "(inverse dynamics, virtual work)" : "(" + set.torque + ")"));
    }
    readout.textContent = lines.join("\n");
  }

  function stop() {
    if (playing !== null) { cancelAnimationFrame(playing.request); playing = null; }
    playBtn.textContent = "play";
  }

  // Plays the trajectory at real speed from the current frame.
  function play() {
    var fr = D.motion.frames;
    if (state.index >= fr.length - 1) { state.index = 0; }
    var t0 = fr[state.index][0];
    var wall0 = performance.now();
    playBtn.textContent = "pause";
    function tick(now) {
      var t = t0 + (now - wall0) / 1000;
      var lo = 0, hi = fr.length - 1;
      while (lo < hi) {
        var mid = (lo + hi + 1) >> 1;
        if (fr[mid][0] <= t) { lo = mid; } else { hi = mid - 1; }
      }
      state.index = lo;
      slider.value = String(lo);
      draw();
      if (lo >= fr.length - 1) { stop(); } else { playing.request = requestAnimationFrame(tick); }
    }
    playing = { request: requestAnimationFrame(tick) };
  }

  function fillMembers() {
    memberSel.innerHTML = "";
    if (state.set === "motion") {
      memberSel.disabled = true;
      slider.disabled = false;
      playBtn.disabled = false;
      return;
    }
    D[state.set].labels.forEach(function (l, k) {
      var o = document.createElement("option");
      o.value = String(k);
      o.textContent = l;
      memberSel.appendChild(o);
    });
    memberSel.disabled = false;
    slider.disabled = true;
    playBtn.disabled = true;
  }

  setSel.addEventListener("change", function () {
    stop();
    state.set = setSel.value;
    state.index = state.set === "motion" ? Number(slider.value) : 0;
    fillMembers();
    draw();
  });
  memberSel.addEventListener("change", function () {
    state.index = Number(memberSel.value);
    draw();
  });
  slider.addEventListener("input", function () {
    stop();
    state.index = Number(slider.value);
    draw();
  });
  playBtn.addEventListener("click", function () {
    if (playing !== null) { stop(); } else { play(); }
  });

  var drag = null;
  canvas.addEventListener("pointerdown", function (e) {
    drag = { x: e.clientX, y: e.clientY, yaw: view.yaw, pitch: view.pitch };
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener("pointermove", function (e) {
    if (drag === null) { return; }
    view.yaw = drag.yaw - 0.4 * (e.clientX - drag.x);
    view.pitch = Math.max(-85, Math.min(85, drag.pitch + 0.4 * (e.clientY - drag.y)));
    draw();
  });
  canvas.addEventListener("pointerup", function () { drag = null; });
  canvas.addEventListener("wheel", function (e) {
    e.preventDefault();
    view.dist = Math.max(0.2 * view0.dist, Math.min(5 * view0.dist, view.dist * Math.exp(0.001 * e.deltaY)));
    draw();
  }, { passive: false });
  canvas.addEventListener("dblclick", function () {
    view.yaw = view0.yaw; view.pitch = view0.pitch; view.dist = view0.dist;
    draw();
  });

  fillMembers();
  draw();
  // For tests and the curious: the frame count, the drawing check and the view.
  window.rrs3Viewer = {
    frames: D.motion.frames.length,
    closureError: closureError,
    view: view,
    redraw: draw
  };
})();
