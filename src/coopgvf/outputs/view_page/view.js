(function () {
  "use strict";
  const data = JSON.parse(document.getElementById("coopgvf-data").textContent);
  const N = data.n_agents, S = data.t.length, T = data.t;
  const canvas = document.getElementById("view");
  const ctx = canvas.getContext("2d");
  const ui = {
    play: document.getElementById("play"), time: document.getElementById("time"),
    clock: document.getElementById("clock"), frame: document.getElementById("frame"),
    speed: document.getElementById("speed"), trail: document.getElementById("trail"),
    loop: document.getElementById("loop"), reset: document.getElementById("reset"),
    follow: document.getElementById("follow"),
    info: document.getElementById("info"), legend: document.getElementById("legend"),
  };
  const is3d = data.dim === 3;
  const span = S > 1 ? T[S - 1] - T[0] : 0;
  const state = {
    k: 0, frame: "P", playing: false, simTime: T[0], last: null, scheduled: false,
    drawn: false, az: 0, el: 0, zoom: 1, panX: 0, panY: 0,
  };

  // -- data access -------------------------------------------------------------------
  function point(arr, j) {
    const x = arr[3 * j], y = arr[3 * j + 1], z = arr[3 * j + 2];
    return (x === null || y === null || z === null) ? null : [x, y, z];
  }
  function agent(frame, k, i) {
    return point(frame === "I" ? data.agents_inertial : data.agents_moving, k * N + i);
  }
  function pathAt(frame, k) {
    if (frame === "P") return data.path_moving;
    const pi = data.path_inertial;
    if (!pi) return null;
    const keys = pi.samples, m = pi.points.length / keys.length;
    const at = function (j) { return pi.points.slice(j * m, (j + 1) * m); };
    if (k <= keys[0]) return at(0);
    if (k >= keys[keys.length - 1]) return at(keys.length - 1);
    let lo = 0, hi = keys.length - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (keys[mid] <= k) lo = mid; else hi = mid; }
    const t0 = T[keys[lo]], t1 = T[keys[hi]];
    const f = t1 > t0 ? (T[k] - t0) / (t1 - t0) : 0;
    const out = new Array(m);
    for (let c = 0; c < m; c++) {
      const a = pi.points[lo * m + c], b = pi.points[hi * m + c];
      out[c] = a === null ? b : (b === null ? a : a + f * (b - a));
    }
    return out;
  }

  // -- bounds of each frame, for the projection and the axes ----------------------------
  function bounds(frame) {
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    const add = function (arr) {
      if (!arr) return;
      for (let j = 0; j < arr.length; j += 3) {
        const x = arr[j], y = arr[j + 1], z = arr[j + 2];
        if (x === null || y === null || z === null) continue;
        if (x < lo[0]) lo[0] = x; if (x > hi[0]) hi[0] = x;
        if (y < lo[1]) lo[1] = y; if (y > hi[1]) hi[1] = y;
        if (z < lo[2]) lo[2] = z; if (z > hi[2]) hi[2] = z;
      }
    };
    if (frame === "I") {
      add(data.agents_inertial); add(data.target);
      if (data.path_inertial) add(data.path_inertial.points);
    } else {
      add(data.agents_moving); add(data.path_moving); add([0, 0, 0]);
    }
    for (let c = 0; c < 3; c++) if (!(lo[c] <= hi[c])) { lo[c] = -1; hi[c] = 1; }
    const center = [0, 1, 2].map(function (c) { return 0.5 * (lo[c] + hi[c]); });
    let radius = 0;
    for (let c = 0; c < 3; c++) radius = Math.max(radius, 0.5 * (hi[c] - lo[c]));
    return { lo: lo, hi: hi, center: center, radius: Math.max(radius, 1e-9) };
  }
  const frames = { P: bounds("P"), I: bounds("I") };
  // following the target in {I}: a box around it as large as the scene in {P}
  function currentBounds(frame, k) {
    const p = frame === "I" && ui.follow.checked ? point(data.target, k) : null;
    if (p === null) return frames[frame];
    const R = 1.15 * frames.P.radius, lo = [0, 0, 0], hi = [0, 0, 0];
    for (let c = 0; c < 3; c++) { lo[c] = p[c] - R; hi[c] = p[c] + R; }
    if (!is3d) { lo[2] = 0; hi[2] = 0; }
    return { lo: lo, hi: hi, center: p.slice(), radius: R };
  }

  // -- projection ----------------------------------------------------------------------
  let W = 1, H = 1;
  function resetView() {
    state.az = is3d ? Math.PI / 6 : 0;
    state.el = is3d ? 0.45 : Math.PI / 2;
    state.zoom = 1; state.panX = 0; state.panY = 0;
  }
  function projector(b) {
    const ca = Math.cos(state.az), sa = Math.sin(state.az);
    const ce = Math.cos(state.el), se = Math.sin(state.el);
    const s = state.zoom * 0.42 * Math.min(W, H) / (b.radius * (is3d ? 1.35 : 1.0));
    const cx = W / 2 + state.panX, cy = H / 2 + state.panY;
    return function (p) {
      const dx = p[0] - b.center[0], dy = p[1] - b.center[1], dz = p[2] - b.center[2];
      const u = dx * ca + dy * sa, v = -dx * sa + dy * ca;
      return [cx + s * u, cy - s * (v * se + dz * ce), v * ce - dz * se];
    };
  }

  // -- drawing -------------------------------------------------------------------------
  function niceStep(range) {
    const raw = range / 6, p = Math.pow(10, Math.floor(Math.log10(raw)));
    const f = raw / p;
    return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
  }
  function fmt(v, step) {
    const d = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
    return v.toFixed(Math.min(d, 6));
  }
  function line(P, a, b) {
    const pa = P(a), pb = P(b);
    ctx.moveTo(pa[0], pa[1]); ctx.lineTo(pb[0], pb[1]);
  }
  function text(P, p, s, dx, dy) {
    const q = P(p); ctx.fillText(s, q[0] + (dx || 0), q[1] + (dy || 0));
  }
  function drawAxes(P, b) {
    const lo = b.lo, hi = b.hi;
    const zb = lo[2];
    ctx.lineWidth = 1;
    ctx.font = "11px system-ui, sans-serif";
    ctx.fillStyle = "#666";
    // a grid on the floor of the box (z = 0 in 2-D), with ticks along two edges
    const steps = [0, 1, 2].map(function (c) { return niceStep(Math.max(hi[c] - lo[c], 1e-9)); });
    ctx.strokeStyle = "#e4e4e4";
    ctx.beginPath();
    for (let c = 0; c < 2; c++) {
      const o = 1 - c, st = steps[c];
      for (let v = Math.ceil(lo[c] / st) * st; v <= hi[c] + 1e-9 * st; v += st) {
        const a = [0, 0, zb], e = [0, 0, zb];
        a[c] = v; e[c] = v; a[o] = lo[o]; e[o] = hi[o];
        line(P, a, e);
      }
    }
    ctx.stroke();
    ctx.strokeStyle = "#999";
    ctx.beginPath();
    const corners = [[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]];
    for (let j = 0; j < 4; j++) {
      const a = corners[j], e = corners[(j + 1) % 4];
      line(P, [a[0], a[1], zb], [e[0], e[1], zb]);
      if (is3d) {
        line(P, [a[0], a[1], hi[2]], [e[0], e[1], hi[2]]);
        line(P, [a[0], a[1], lo[2]], [a[0], a[1], hi[2]]);
      }
    }
    ctx.stroke();
    ctx.textAlign = "center"; ctx.textBaseline = "top";
    for (let v = Math.ceil(lo[0] / steps[0]) * steps[0]; v <= hi[0] + 1e-9 * steps[0];
         v += steps[0]) text(P, [v, lo[1], zb], fmt(v, steps[0]), 0, 4);
    ctx.textAlign = "right"; ctx.textBaseline = "middle";
    for (let v = Math.ceil(lo[1] / steps[1]) * steps[1]; v <= hi[1] + 1e-9 * steps[1];
         v += steps[1]) text(P, [lo[0], v, zb], fmt(v, steps[1]), -5, 0);
    if (is3d) {
      for (let v = Math.ceil(lo[2] / steps[2]) * steps[2]; v <= hi[2] + 1e-9 * steps[2];
           v += steps[2]) text(P, [lo[0], lo[1], v], fmt(v, steps[2]), -5, 0);
    }
    ctx.fillStyle = "#333"; ctx.font = "bold 12px system-ui, sans-serif";
    ctx.textAlign = "center"; ctx.textBaseline = "middle";
    text(P, [hi[0], lo[1], zb], "x", 14, 14);
    text(P, [lo[0], hi[1], zb], "y", -14, -10);
    if (is3d) text(P, [lo[0], lo[1], hi[2]], "z", 0, -14);
  }
  function polyline(P, arr, from, to) {
    let pen = false;
    ctx.beginPath();
    for (let j = from; j < to; j++) {
      const p = point(arr, j);
      if (p === null) { pen = false; continue; }
      const q = P(p);
      if (pen) ctx.lineTo(q[0], q[1]); else ctx.moveTo(q[0], q[1]);
      pen = true;
    }
    ctx.stroke();
  }
  function trailIndices(k) {
    const frac = Number(ui.trail.value);
    if (!(frac > 0) || k === 0) return [];
    const length = frac >= 1 ? Infinity : Math.max(frac * span, 1e-9);
    let lo = k;
    while (lo > 0 && T[k] - T[lo - 1] <= length) lo--;
    const step = Math.max(1, Math.floor((k - lo) / 120));
    const out = [];
    for (let j = k; j >= lo; j -= step) out.push(j);
    if (out[out.length - 1] !== lo) out.push(lo);
    return out.reverse();
  }
  function draw() {
    state.scheduled = false;
    const frame = state.frame, k = state.k, b = currentBounds(frame, k);
    const P = projector(b);
    ctx.setTransform(window.devicePixelRatio || 1, 0, 0, window.devicePixelRatio || 1, 0, 0);
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, W, H);
    ctx.lineJoin = "round"; ctx.lineCap = "round";
    drawAxes(P, b);

    // the path
    const path = pathAt(frame, k);
    if (path) {
      ctx.strokeStyle = "rgba(120,120,120,0.85)"; ctx.lineWidth = frame === "P" ? 2.5 : 1.8;
      polyline(P, path, 0, path.length / 3);
    }
    // the target: its track, position and heading in {I}; the origin of {P}
    ctx.strokeStyle = "#000"; ctx.fillStyle = "#000";
    if (frame === "I") {
      ctx.setLineDash([5, 4]); ctx.lineWidth = 1; ctx.globalAlpha = 0.6;
      polyline(P, data.target, 0, k + 1);
      ctx.setLineDash([]); ctx.globalAlpha = 1;
      const p = point(data.target, k), h = point(data.heading, k);
      if (p) {
        const q = P(p), L = 0.12 * b.radius;
        if (h) {
          ctx.lineWidth = 2.5; ctx.beginPath();
          line(P, p, [p[0] + L * h[0], p[1] + L * h[1], p[2] + L * h[2]]); ctx.stroke();
        }
        ctx.fillRect(q[0] - 5, q[1] - 5, 10, 10);
      }
    } else {
      const q = P([0, 0, 0]);
      ctx.lineWidth = 1.5; ctx.beginPath();
      ctx.moveTo(q[0] - 7, q[1]); ctx.lineTo(q[0] + 7, q[1]);
      ctx.moveTo(q[0], q[1] - 7); ctx.lineTo(q[0], q[1] + 7); ctx.stroke();
    }
    // fading trails, in a few bands of opacity
    const idx = trailIndices(k);
    if (idx.length > 1) {
      const bands = Math.min(16, idx.length - 1);
      ctx.lineWidth = 2;
      for (let i = 0; i < N; i++) {
        ctx.strokeStyle = data.colors[i];
        for (let band = 0; band < bands; band++) {
          const j0 = Math.floor(band * (idx.length - 1) / bands);
          const j1 = Math.floor((band + 1) * (idx.length - 1) / bands);
          ctx.globalAlpha = 0.9 * Math.pow((band + 1) / bands, 1.5);
          ctx.beginPath();
          let pen = false;
          for (let j = j0; j <= j1; j++) {
            const p = agent(frame, idx[j], i);
            if (p === null) { pen = false; continue; }
            const q = P(p);
            if (pen) ctx.lineTo(q[0], q[1]); else ctx.moveTo(q[0], q[1]);
            pen = true;
          }
          ctx.stroke();
        }
      }
      ctx.globalAlpha = 1;
    }
    // formation links
    ctx.strokeStyle = "#000"; ctx.lineWidth = 1.5;
    ctx.beginPath();
    for (const e of data.edges) {
      const a = agent(frame, k, e[0] - 1), c = agent(frame, k, e[1] - 1);
      if (a && c) line(P, a, c);
    }
    ctx.stroke();
    // agents, far ones first
    const order = [];
    for (let i = 0; i < N; i++) {
      const p = agent(frame, k, i);
      if (p) order.push([i, P(p)]);
    }
    order.sort(function (a, c) { return c[1][2] - a[1][2]; });
    const r = N > 50 ? 3.5 : 6;
    ctx.lineWidth = 1; ctx.strokeStyle = "#000";
    ctx.font = "11px system-ui, sans-serif"; ctx.textAlign = "left";
    ctx.textBaseline = "bottom";
    for (const item of order) {
      const q = item[1];
      ctx.fillStyle = data.colors[item[0]];
      ctx.beginPath(); ctx.arc(q[0], q[1], r, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      if (N <= 12) {
        ctx.fillStyle = "#222"; ctx.fillText(String(item[0] + 1), q[0] + r, q[1] - r);
      }
    }
    // the frame's name
    ctx.fillStyle = "#444"; ctx.font = "bold 13px system-ui, sans-serif";
    ctx.textAlign = "center"; ctx.textBaseline = "top";
    ctx.fillText(frame === "P" ? "in {P} (moving frame)" : "in {I} (inertial frame)", W / 2, 8);

    ui.clock.textContent = "t = " + T[k].toFixed(2) + " / " + T[S - 1].toFixed(2) + " s";
    if (String(ui.time.value) !== String(k)) ui.time.value = String(k);
    if (!state.drawn) {
      state.drawn = true;
      document.body.dataset.agentsDrawn = String(order.length);
      window.coopgvfReady = true;
    }
  }
  function request() {
    if (!state.scheduled) { state.scheduled = true; window.requestAnimationFrame(draw); }
  }

  // -- time ----------------------------------------------------------------------------
  function indexAt(time) {
    let lo = 0, hi = S - 1;
    if (time >= T[hi]) return hi;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (T[mid] <= time) lo = mid; else hi = mid; }
    return lo;
  }
  function setPlaying(on) {
    state.playing = on && S > 1;
    ui.play.innerHTML = state.playing ? "&#10074;&#10074; pause" : "&#9654; play";
    if (state.playing) {
      if (state.k >= S - 1) { state.k = 0; }
      state.simTime = T[state.k]; state.last = null;
      window.requestAnimationFrame(tick);
    }
  }
  function tick(now) {
    if (!state.playing) return;
    if (state.last !== null) {
      state.simTime += (now - state.last) / 1000 * Number(ui.speed.value);
      if (state.simTime >= T[S - 1]) {
        if (ui.loop.checked) { state.simTime = T[0]; } else { state.simTime = T[S - 1]; }
      }
      state.k = indexAt(state.simTime);
      draw();
      if (state.k >= S - 1 && !ui.loop.checked) { setPlaying(false); return; }
    }
    state.last = now;
    window.requestAnimationFrame(tick);
  }
  function step(by) {
    setPlaying(false);
    state.k = Math.max(0, Math.min(S - 1, state.k + by));
    request();
  }

  // -- interaction ---------------------------------------------------------------------
  function resize() {
    const rect = canvas.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
    W = Math.max(1, rect.width); H = Math.max(1, rect.height);
    canvas.width = Math.round(W * dpr); canvas.height = Math.round(H * dpr);
    request();
  }
  let drag = null;
  canvas.addEventListener("pointerdown", function (ev) {
    drag = { x: ev.clientX, y: ev.clientY, pan: ev.shiftKey || ev.button === 2 };
    canvas.setPointerCapture(ev.pointerId);
    canvas.classList.add("dragging");
  });
  canvas.addEventListener("pointermove", function (ev) {
    if (!drag) return;
    const dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
    drag.x = ev.clientX; drag.y = ev.clientY;
    if (drag.pan) { state.panX += dx; state.panY += dy; }
    else {
      state.az -= dx * 0.01;
      state.el = Math.max(-Math.PI / 2, Math.min(Math.PI / 2, state.el + dy * 0.01));
    }
    request();
  });
  function endDrag(ev) {
    if (!drag) return;
    drag = null;
    if (canvas.hasPointerCapture(ev.pointerId)) canvas.releasePointerCapture(ev.pointerId);
    canvas.classList.remove("dragging");
  }
  canvas.addEventListener("pointerup", endDrag);
  canvas.addEventListener("pointercancel", endDrag);
  canvas.addEventListener("contextmenu", function (ev) { ev.preventDefault(); });
  canvas.addEventListener("wheel", function (ev) {
    ev.preventDefault();
    state.zoom = Math.max(0.05, Math.min(50, state.zoom * Math.exp(-ev.deltaY * 0.0015)));
    request();
  }, { passive: false });
  canvas.addEventListener("dblclick", function () { resetView(); request(); });
  ui.reset.addEventListener("click", function () { resetView(); request(); });
  ui.play.addEventListener("click", function () { setPlaying(!state.playing); });
  ui.time.addEventListener("input", function () {
    setPlaying(false); state.k = Number(ui.time.value); request();
  });
  ui.frame.addEventListener("change", function () { state.frame = ui.frame.value; request(); });
  ui.trail.addEventListener("change", request);
  ui.follow.addEventListener("change", request);
  document.addEventListener("keydown", function (ev) {
    // controls keep their own keys (space clicks a focused button, arrows move the slider)
    if (ev.target && /^(SELECT|INPUT|BUTTON|TEXTAREA)$/.test(ev.target.tagName)) return;
    if (ev.key === " ") { ev.preventDefault(); setPlaying(!state.playing); }
    else if (ev.key === "ArrowRight") { ev.preventDefault(); step(1); }
    else if (ev.key === "ArrowLeft") { ev.preventDefault(); step(-1); }
  });
  window.addEventListener("resize", resize);

  // -- legend and start --------------------------------------------------------------
  function escapeText(s) {
    const d = document.createElement("div"); d.textContent = s; return d.innerHTML;
  }
  let head = "<b>" + escapeText(data.name || "simulation") + "</b>: " + N + " agent" +
    (N === 1 ? "" : "s") + " in " + data.dim + "-D, t = " + T[0].toFixed(2) + "-" +
    T[S - 1].toFixed(2) + " s";
  if (data.status && data.status !== "success") {
    head += "<br><span class=\"failed\">" + escapeText(data.status.toUpperCase() + ": " +
      (data.message || "")) + "</span>";
  }
  ui.info.innerHTML = head;
  const rows = [];
  const shown = Math.min(N, 16);
  for (let i = 0; i < shown; i++) {
    rows.push("<div><i style=\"background:" + data.colors[i] + "\"></i>agent " + (i + 1) +
      "</div>");
  }
  if (N > shown) rows.push("<div>... " + (N - shown) + " more</div>");
  rows.push("<div><i style=\"background:#000;border-radius:0\"></i>target</div>");
  if (data.path_moving) {
    rows.push("<div><i style=\"background:#888;border-color:#888\"></i>path</div>");
  }
  ui.legend.innerHTML = rows.join("");
  if (!data.path_inertial && !data.target) ui.frame.value = "P";
  ui.time.max = String(S - 1);
  resetView();
  resize();
})();
