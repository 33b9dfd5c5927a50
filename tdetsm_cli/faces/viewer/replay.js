/* tdetsm view: the replay page's own renderer and controls (WebGL 1, no libraries).
 *
 * The data (tdetsm_cli/replay.py) holds per run the frames' instants, Pinocchio's pose of
 * every moving joint per frame (float64), the stuck joints, the desired end-effector path
 * and its error; per robot the links, the capsules or meshes and the joint markers.
 *
 * A scene graph of nodes, each with a local and a world 4x4 matrix (column-major, float64):
 * scene -> run (its place in the layout) -> link (oMi * placement, per frame) -> mesh.
 * Only the matrices handed to the GPU are float32.  Triangles are Lambert-shaded (a key and
 * a fill light fixed to the camera, two-sided); paths are line strips.
 */
(function () {
  "use strict";

  const D = JSON.parse(document.getElementById("tdetsm-data").textContent);

  // ------------------------------------------------------------------ data
  function bytes(b64) {
    const bin = atob(b64);
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }
  function typed(b64, T) {
    const u = bytes(b64);
    return new T(u.buffer, 0, u.byteLength / T.BYTES_PER_ELEMENT);
  }
  // the arrays are little-endian, as every platform a browser runs on is; say so if not
  const littleEndian = new Uint8Array(new Uint16Array([1]).buffer)[0] === 1;

  function rgb(hex) {
    const v = parseInt(hex.slice(1), 16);
    return [((v >> 16) & 255) / 255, ((v >> 8) & 255) / 255, (v & 255) / 255];
  }

  // ------------------------------------------------------------------ 4x4 matrices
  function identity() {
    const m = new Float64Array(16);
    m[0] = m[5] = m[10] = m[15] = 1;
    return m;
  }
  function multiply(out, a, b) { // out = a b (out may not alias a or b)
    for (let c = 0; c < 4; c++) {
      for (let r = 0; r < 4; r++) {
        out[4 * c + r] = a[r] * b[4 * c] + a[4 + r] * b[4 * c + 1] +
          a[8 + r] * b[4 * c + 2] + a[12 + r] * b[4 * c + 3];
      }
    }
    return out;
  }
  function fromPose(out, p, o) { // 12 numbers: rotation column-major, then translation
    out[0] = p[o]; out[1] = p[o + 1]; out[2] = p[o + 2]; out[3] = 0;
    out[4] = p[o + 3]; out[5] = p[o + 4]; out[6] = p[o + 5]; out[7] = 0;
    out[8] = p[o + 6]; out[9] = p[o + 7]; out[10] = p[o + 8]; out[11] = 0;
    out[12] = p[o + 9]; out[13] = p[o + 10]; out[14] = p[o + 11]; out[15] = 1;
    return out;
  }
  function translation(x, y, z) {
    const m = identity();
    m[12] = x; m[13] = y; m[14] = z;
    return m;
  }
  function perspective(fovy, aspect, near, far) {
    const f = 1 / Math.tan(fovy / 2), m = new Float64Array(16);
    m[0] = f / aspect; m[5] = f;
    m[10] = (far + near) / (near - far); m[11] = -1;
    m[14] = 2 * far * near / (near - far);
    return m;
  }
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function norm(a) { return Math.hypot(a[0], a[1], a[2]); }
  function unit(a) { const n = norm(a) || 1; return [a[0] / n, a[1] / n, a[2] / n]; }
  function lookAt(eye, target, up) {
    const z = unit(sub(eye, target)), x = unit(cross(up, z)), y = cross(z, x), m = identity();
    m[0] = x[0]; m[4] = x[1]; m[8] = x[2];
    m[1] = y[0]; m[5] = y[1]; m[9] = y[2];
    m[2] = z[0]; m[6] = z[1]; m[10] = z[2];
    m[12] = -(x[0] * eye[0] + x[1] * eye[1] + x[2] * eye[2]);
    m[13] = -(y[0] * eye[0] + y[1] * eye[1] + y[2] * eye[2]);
    m[14] = -(z[0] * eye[0] + z[1] * eye[1] + z[2] * eye[2]);
    return m;
  }
  function apply(m, p) {
    return [m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12],
      m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13],
      m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14]];
  }

  // ------------------------------------------------------------------ scene graph
  function Node(name, parent) {
    this.name = name;
    this.local = identity();
    this.world = identity();
    this.children = [];
    this.items = []; // what is drawn in this node's frame
    if (parent) parent.children.push(this);
  }
  Node.prototype.update = function (parentWorld) {
    if (parentWorld) multiply(this.world, parentWorld, this.local);
    else this.world.set(this.local);
    for (const c of this.children) c.update(this.world);
  };
  const scene = new Node("scene", null);

  // ------------------------------------------------------------------ triangle meshes (CPU)
  // a mesh: {pos: Float32Array, nrm: Float32Array | null, idx: Uint16Array | Uint32Array}
  function basis(d) { // two unit vectors perpendicular to the unit vector d
    const a = Math.abs(d[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0];
    const u = unit(cross(d, a));
    return [u, cross(d, u)];
  }
  function Builder() { this.pos = []; this.nrm = []; this.idx = []; }
  Builder.prototype.vertex = function (p, n) {
    this.pos.push(p[0], p[1], p[2]); this.nrm.push(n[0], n[1], n[2]);
    return this.pos.length / 3 - 1;
  };
  Builder.prototype.quad = function (a, b, c, d) { this.idx.push(a, b, c, a, c, d); };
  Builder.prototype.mesh = function () {
    return {pos: new Float32Array(this.pos), nrm: new Float32Array(this.nrm), idx: new Uint16Array(this.idx)};
  };
  // a tube of radius r from a to b (open), and optionally caps: "flat" discs or "round" hemispheres
  function tube(B, a, b, r, caps, segments) {
    const axis = sub(b, a), len = norm(axis);
    if (!(len > 0)) return;
    const d = unit(axis), uv = basis(d), u = uv[0], v = uv[1], n = segments;
    const ring = (c, off) => {
      const first = B.pos.length / 3;
      for (let i = 0; i <= n; i++) {
        const t = 2 * Math.PI * i / n, cs = Math.cos(t), sn = Math.sin(t);
        const dir = [cs * u[0] + sn * v[0], cs * u[1] + sn * v[1], cs * u[2] + sn * v[2]];
        B.vertex([c[0] + r * dir[0] + off * d[0], c[1] + r * dir[1] + off * d[1], c[2] + r * dir[2] + off * d[2]], dir);
      }
      return first;
    };
    const r0 = ring(a, 0), r1 = ring(b, 0);
    for (let i = 0; i < n; i++) B.quad(r0 + i, r0 + i + 1, r1 + i + 1, r1 + i);
    for (const [c, s] of [[a, -1], [b, 1]]) {
      if (caps === "flat") {
        const centre = B.vertex(c, [s * d[0], s * d[1], s * d[2]]), first = B.pos.length / 3;
        for (let i = 0; i <= n; i++) {
          const t = 2 * Math.PI * i / n, cs = Math.cos(t), sn = Math.sin(t);
          B.vertex([c[0] + r * (cs * u[0] + sn * v[0]), c[1] + r * (cs * u[1] + sn * v[1]), c[2] + r * (cs * u[2] + sn * v[2])], [s * d[0], s * d[1], s * d[2]]);
        }
        for (let i = 0; i < n; i++) B.idx.push(centre, first + i, first + i + 1);
      } else if (caps === "round") {
        hemisphere(B, c, [s * d[0], s * d[1], s * d[2]], r, n);
      }
    }
  }
  function hemisphere(B, c, d, r, n) { // the half of a sphere on d's side
    const uv = basis(d), u = uv[0], v = uv[1], rings = Math.max(3, n >> 2), first = B.pos.length / 3;
    for (let k = 0; k <= rings; k++) {
      const phi = (Math.PI / 2) * k / rings, cp = Math.cos(phi), sp = Math.sin(phi);
      for (let i = 0; i <= n; i++) {
        const t = 2 * Math.PI * i / n, cs = Math.cos(t), sn = Math.sin(t);
        const dir = [cp * (cs * u[0] + sn * v[0]) + sp * d[0], cp * (cs * u[1] + sn * v[1]) + sp * d[1], cp * (cs * u[2] + sn * v[2]) + sp * d[2]];
        B.vertex([c[0] + r * dir[0], c[1] + r * dir[1], c[2] + r * dir[2]], dir);
      }
    }
    for (let k = 0; k < rings; k++) {
      for (let i = 0; i < n; i++) {
        const a = first + k * (n + 1) + i, b = a + n + 1;
        B.quad(a, a + 1, b + 1, b);
      }
    }
  }
  function sphere(r) {
    const B = new Builder();
    hemisphere(B, [0, 0, 0], [0, 0, 1], r, 16);
    hemisphere(B, [0, 0, 0], [0, 0, -1], r, 16);
    return B.mesh();
  }
  function smoothNormals(pos, idx) { // area-weighted vertex normals (no derivatives extension)
    const n = new Float32Array(pos.length);
    for (let i = 0; i < idx.length; i += 3) {
      const a = 3 * idx[i], b = 3 * idx[i + 1], c = 3 * idx[i + 2];
      const f = cross([pos[b] - pos[a], pos[b + 1] - pos[a + 1], pos[b + 2] - pos[a + 2]],
        [pos[c] - pos[a], pos[c + 1] - pos[a + 1], pos[c + 2] - pos[a + 2]]);
      for (const k of [a, b, c]) { n[k] += f[0]; n[k + 1] += f[1]; n[k + 2] += f[2]; }
    }
    return n;
  }

  // ------------------------------------------------------------------ WebGL
  const canvas = document.getElementById("view");
  let gl = null;
  try {
    gl = canvas.getContext("webgl", {antialias: true, preserveDrawingBuffer: true, alpha: false});
  } catch (e) {
    gl = null;
  }
  const ext = {uint: gl && gl.getExtension("OES_element_index_uint"), derivatives: gl && gl.getExtension("OES_standard_derivatives")};
  const TRI_VS = "attribute vec3 a_pos; attribute vec3 a_nrm; uniform mat4 u_mv; uniform mat4 u_p;" +
    "varying vec3 v_pos; varying vec3 v_nrm;" +
    "void main() { vec4 p = u_mv * vec4(a_pos, 1.0); v_pos = p.xyz; v_nrm = (u_mv * vec4(a_nrm, 0.0)).xyz; gl_Position = u_p * p; }";
  function triFS(derivatives, precision) {
    return (derivatives ? "#extension GL_OES_standard_derivatives : enable\n" : "") +
      "precision " + precision + " float; uniform vec3 u_colour; uniform float u_alpha; uniform float u_flat;" +
      "varying vec3 v_pos; varying vec3 v_nrm;" +
      "void main() { vec3 n;" +
      (derivatives ? "if (u_flat > 0.5) { n = normalize(cross(dFdx(v_pos), dFdy(v_pos))); } else " : "") +
      "{ n = normalize(v_nrm); if (dot(n, v_pos) > 0.0) n = -n; }" + // two-sided: face the eye
      "vec3 key = normalize(vec3(0.35, 0.55, 1.0)); vec3 fill = normalize(vec3(-0.7, -0.3, 0.45));" +
      "float l = 0.30 + 0.62 * max(dot(n, key), 0.0) + 0.20 * max(dot(n, fill), 0.0);" +
      "gl_FragColor = vec4(min(u_colour * l, vec3(1.0)), u_alpha); }";
  }
  const LINE_VS = "attribute vec3 a_pos; attribute float a_dist; uniform mat4 u_mv; uniform mat4 u_p;" +
    "varying float v_dist; void main() { v_dist = a_dist; gl_Position = u_p * u_mv * vec4(a_pos, 1.0); }";
  const LINE_FS = "precision mediump float; uniform vec3 u_colour; uniform float u_alpha; uniform float u_dash;" +
    "varying float v_dist; void main() { if (u_dash > 0.0 && mod(v_dist, 2.0 * u_dash) > u_dash) discard;" +
    "gl_FragColor = vec4(u_colour, u_alpha); }";

  function program(vs, fs) {
    const p = gl.createProgram();
    for (const [type, src] of [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]]) {
      const s = gl.createShader(type);
      gl.shaderSource(s, src);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error("shader: " + gl.getShaderInfoLog(s));
      gl.attachShader(p, s);
    }
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error("program: " + gl.getProgramInfoLog(p));
    const loc = {};
    for (const name of ["a_pos", "a_nrm", "a_dist"]) loc[name] = gl.getAttribLocation(p, name);
    for (const name of ["u_mv", "u_p", "u_colour", "u_alpha", "u_flat", "u_dash"]) loc[name] = gl.getUniformLocation(p, name);
    return {p: p, loc: loc};
  }
  let TRI = null, LINE = null;
  if (gl) {
    try {
      const hp = gl.getShaderPrecisionFormat(gl.FRAGMENT_SHADER, gl.HIGH_FLOAT);
      TRI = program(TRI_VS, triFS(!!ext.derivatives, hp && hp.precision > 0 ? "highp" : "mediump"));
      LINE = program(LINE_VS, LINE_FS);
    } catch (e) {
      gl = null;
      console.warn(String(e));
    }
  }
  function buffer(data, target) {
    const b = gl.createBuffer();
    gl.bindBuffer(target || gl.ARRAY_BUFFER, b);
    gl.bufferData(target || gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
    return b;
  }
  function upload(mesh, flat) { // -> a GPU mesh, or null where it cannot be drawn
    if (!gl) return null;
    if (mesh.idx instanceof Uint32Array && !ext.uint) return null;
    const useFlat = flat && !!ext.derivatives;
    const nrm = mesh.nrm || smoothNormals(mesh.pos, mesh.idx);
    return {
      pos: buffer(mesh.pos), nrm: buffer(nrm), idx: buffer(mesh.idx, gl.ELEMENT_ARRAY_BUFFER),
      count: mesh.idx.length, type: mesh.idx instanceof Uint32Array ? gl.UNSIGNED_INT : gl.UNSIGNED_SHORT,
      flat: useFlat,
    };
  }
  function lineBuffers(points, count) { // points: Float32Array (3 per point); dist: along the line
    const dist = new Float32Array(count);
    for (let i = 1; i < count; i++) {
      dist[i] = dist[i - 1] + Math.hypot(points[3 * i] - points[3 * i - 3], points[3 * i + 1] - points[3 * i - 2], points[3 * i + 2] - points[3 * i - 1]);
    }
    return gl ? {pos: buffer(points), dist: buffer(dist)} : null;
  }

  // ------------------------------------------------------------------ robots and runs
  const STUCK = rgb(D.colours.stuck), DESIRED = rgb(D.colours.desired), JOINT = [0.2, 0.2, 0.22];
  const robots = D.robots.map(function (R) {
    const r = R.radius, parts = R.links.map(() => []);
    R.capsules.forEach(function (c) {
      const B = new Builder();
      tube(B, c.slice(1, 4), c.slice(4, 7), r, "round", 20);
      parts[c[0]].push({mesh: upload(B.mesh(), false), flat: false});
    });
    R.pedestals.forEach(function (c) {
      const B = new Builder();
      tube(B, c.slice(1, 4), c.slice(4, 7), 2 * r, "flat", 28);
      parts[c[0]].push({mesh: upload(B.mesh(), false), flat: false, grey: true});
    });
    const meshes = R.meshes.map(function (m) {
      const idx = m.index === "u16" ? typed(m.triangles, Uint16Array) : typed(m.triangles, Uint32Array);
      return {link: m.link, placement: Float64Array.from(m.placement), gpu: upload({pos: typed(m.vertices, Float32Array), nrm: null, idx: idx}, true)};
    });
    const markers = R.joints.map(function (J) {
      const B = new Builder(), d = unit(J.axis), h = 1.6 * r, o = J.origin;
      tube(B, [o[0] - h * d[0], o[1] - h * d[1], o[2] - h * d[2]], [o[0] + h * d[0], o[1] + h * d[1], o[2] + h * d[2]], 1.45 * r, "flat", 20);
      return {link: J.link, mesh: upload(B.mesh(), false)};
    });
    return {R: R, parts: parts, meshes: meshes, markers: markers, tip: upload(sphere(0.9 * r), false), dot: upload(sphere(0.6 * r), false)};
  });

  let K = D.magnify, clock = 0, playing = false, speed = 1, layout = D.layout;
  const runs = D.runs.map(function (U, index) {
    const robot = robots[U.robot], R = robot.R, nj = R.joints.length;
    const run = {
      U: U, index: index, robot: robot, colour: rgb(U.colour),
      t: typed(U.t, Float64Array), poses: typed(U.poses, Float64Array), stuck: typed(U.stuck, Uint8Array),
      desired: typed(U.desired, Float32Array), error: typed(U.error, Float32Array),
      frames: U.frames, frame: 0, node: new Node(U.name, scene), links: [], markers: [],
    };
    run.nPoses = run.poses.length / (12 * U.frames);
    R.links.forEach(function (L, k) {
      const node = new Node(L.name, run.node);
      node.placement = Float64Array.from(L.placement);
      node.joint = L.joint;
      node.local.set(node.placement);
      for (const p of robot.parts[k]) node.items.push({gpu: p.mesh, kind: "tri", role: p.grey ? "base" : "link"});
      run.links.push(node);
    });
    for (const m of robot.meshes) {
      const node = new Node("mesh", run.links[m.link]);
      node.local.set(m.placement);
      node.items.push({gpu: m.gpu, kind: "tri", role: "link"});
    }
    robot.markers.forEach(function (m, j) {
      const item = {gpu: m.mesh, kind: "tri", role: "joint", joint: j};
      run.links[m.link].items.push(item);
      run.markers.push(item);
    });
    run.nj = nj;
    run.tipNode = new Node("tip", run.node);
    run.tipNode.items.push({gpu: robot.tip, kind: "tri", role: "tip"});
    run.desNode = new Node("desired tip", run.node);
    run.desNode.items.push({gpu: robot.dot, kind: "tri", role: "desired"});
    run.actual = new Float32Array(run.desired.length);
    run.desiredLine = lineBuffers(run.desired, U.frames);
    run.node.items.push({kind: "line", role: "desired", line: run.desiredLine, count: U.frames});
    run.actualItem = {kind: "line", role: "actual", line: null, count: 1};
    run.node.items.push(run.actualItem);
    return run;
  });
  function magnified(run, k) { // desired + K (actual - desired), in float64
    const d = run.desired, e = run.error;
    return [d[3 * k] + K * e[3 * k], d[3 * k + 1] + K * e[3 * k + 1], d[3 * k + 2] + K * e[3 * k + 2]];
  }
  function setMagnify(value) {
    K = value;
    for (const run of runs) {
      for (let k = 0; k < run.frames; k++) {
        const p = magnified(run, k);
        run.actual[3 * k] = p[0]; run.actual[3 * k + 1] = p[1]; run.actual[3 * k + 2] = p[2];
      }
      run.actualItem.line = lineBuffers(run.actual, run.frames);
    }
  }
  setMagnify(K);

  const tMin = Math.min.apply(null, runs.map((u) => u.t[0]));
  const tMax = Math.max.apply(null, runs.map((u) => u.t[u.frames - 1]));
  function nearest(ts, n, t) {
    let lo = 0, hi = n - 1;
    if (t <= ts[0]) return 0;
    if (t >= ts[hi]) return hi;
    while (hi - lo > 1) { const m = (lo + hi) >> 1; if (ts[m] <= t) lo = m; else hi = m; }
    return t - ts[lo] <= ts[hi] - t ? lo : hi;
  }
  const tmp = identity();
  function show(run, k) { // put the run's links, joints and tips at frame k
    run.frame = k;
    const base = k * run.nPoses * 12;
    for (const node of run.links) {
      if (node.joint >= 0) multiply(node.local, fromPose(tmp, run.poses, base + 12 * node.joint), node.placement);
    }
    const d = run.desired;
    run.desNode.local.set(translation(d[3 * k], d[3 * k + 1], d[3 * k + 2]));
    const p = magnified(run, k);
    run.tipNode.local.set(translation(p[0], p[1], p[2]));
    run.actualItem.count = k + 1;
  }
  function stuckAt(run, j) { return run.stuck[run.frame * run.nj + j] === 1; }
  function seek(t) {
    clock = Math.min(Math.max(t, tMin), tMax);
    for (const run of runs) show(run, nearest(run.t, run.frames, t));
    scene.update(null);
    updateTime();
    draw();
  }

  // ------------------------------------------------------------------ layout and camera
  function contentBox(run) { // in the run's own frame: the paths, the links over the frames
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    const add = (p) => { for (let i = 0; i < 3; i++) { lo[i] = Math.min(lo[i], p[i]); hi[i] = Math.max(hi[i], p[i]); } };
    for (let k = 0; k < run.frames; k++) add([run.desired[3 * k], run.desired[3 * k + 1], run.desired[3 * k + 2]]);
    const step = Math.max(1, Math.floor(run.frames / 50));
    for (let k = 0; k < run.frames; k += step) {
      show(run, k);
      run.node.update(identity());
      for (const node of run.links) add([node.world[12], node.world[13], node.world[14]]);
      for (const c of run.robot.R.capsules) add(apply(run.links[c[0]].world, c.slice(4, 7)));
    }
    const low = lo[2]; // the lowest point the run reaches, before the base is added
    add([0, 0, 0]);
    const m = 4 * run.robot.R.radius * (run.robot.R.source === "meshes" ? 2 : 1);
    return {lo: lo.map((x) => x - m), hi: hi.map((x) => x + m), low: low};
  }
  const boxes = runs.map(contentBox);
  // the floor grid: the base plane z = 0, or where a run reaches below it (an arm reaching
  // under its base: the UR5 on `track`), the lowest point any run reaches, so that no link is
  // drawn through the floor
  const floorZ = Math.min(0, ...runs.map((run, i) => apply(run.node.local, [0, 0, boxes[i].low])[2]));
  const oneRobot = runs.every((u) => u.U.robot === runs[0].U.robot);
  function setLayout(mode) {
    layout = mode === "ghost" && oneRobot ? "ghost" : "side";
    let x = 0;
    runs.forEach(function (run, i) {
      const b = boxes[i];
      if (layout === "side") {
        if (i > 0) x += 0.15 * (boxes[i - 1].hi[0] - boxes[i - 1].lo[0]);
        run.node.local.set(translation(x - b.lo[0], 0, 0));
        x += b.hi[0] - b.lo[0];
      } else {
        run.node.local.set(identity());
      }
      run.alpha = layout === "ghost" && i > 0 ? 0.35 : 1;
    });
    scene.update(null);
    layoutSelect.value = layout;
    fit();
  }
  const camera = {target: [0, 0, 0], distance: 3, azimuth: -1.2, elevation: 0.35, fov: 35 * Math.PI / 180};
  let home = null;
  function fit() {
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    runs.forEach(function (run, i) {
      for (const c of [0, 1]) for (const d of [0, 1]) for (const e of [0, 1]) {
        const b = boxes[i], p = apply(run.node.local, [[b.lo, b.hi][c][0], [b.lo, b.hi][d][1], [b.lo, b.hi][e][2]]);
        for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], p[k]); hi[k] = Math.max(hi[k], p[k]); }
      }
    });
    camera.target = [0, 1, 2].map((k) => (lo[k] + hi[k]) / 2);
    const radius = Math.max(1e-3, norm(sub(hi, lo)) / 2);
    camera.distance = 1.05 * radius / Math.sin(camera.fov / 2);
    camera.azimuth = -Math.PI / 2 + 0.35;
    camera.elevation = 0.3;
    home = JSON.stringify(camera);
    draw();
  }
  function eye() {
    const c = Math.cos(camera.elevation), t = camera.target, r = camera.distance;
    return [t[0] + r * c * Math.cos(camera.azimuth), t[1] + r * c * Math.sin(camera.azimuth), t[2] + r * Math.sin(camera.elevation)];
  }

  // ------------------------------------------------------------------ drawing
  const BACKGROUND = [0.957, 0.957, 0.949];
  let pending = false;
  function draw() { // on the next animation frame, once
    if (!gl || pending) return;
    pending = true;
    requestAnimationFrame(function () { pending = false; render(); });
  }
  let grid = null;
  function gridLines() {
    const lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
    runs.forEach(function (run, i) {
      for (const p of [boxes[i].lo, boxes[i].hi]) {
        const q = apply(run.node.local, p);
        for (let k = 0; k < 2; k++) { lo[k] = Math.min(lo[k], q[k]); hi[k] = Math.max(hi[k], q[k]); }
      }
    });
    const span = Math.max(hi[0] - lo[0], hi[1] - lo[1]);
    const step = Math.pow(10, Math.floor(Math.log10(span / 4))), pts = [];
    const x0 = Math.floor(lo[0] / step) * step, x1 = Math.ceil(hi[0] / step) * step;
    const y0 = Math.floor(lo[1] / step) * step, y1 = Math.ceil(hi[1] / step) * step;
    for (let x = x0; x <= x1 + step / 2; x += step) pts.push(x, y0, floorZ, x, y1, floorZ);
    for (let y = y0; y <= y1 + step / 2; y += step) pts.push(x0, y, floorZ, x1, y, floorZ);
    return {line: lineBuffers(new Float32Array(pts), pts.length / 3), count: pts.length / 3};
  }
  function resize() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(canvas.clientWidth * dpr)), h = Math.max(1, Math.round(canvas.clientHeight * dpr));
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  }
  function render() {
    if (!gl) return;
    resize();
    gl.viewport(0, 0, canvas.width, canvas.height);
    gl.clearColor(BACKGROUND[0], BACKGROUND[1], BACKGROUND[2], 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.depthFunc(gl.LEQUAL);
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
    const V = lookAt(eye(), camera.target, [0, 0, 1]);
    const near = camera.distance / 200, far = camera.distance * 50;
    const P = new Float32Array(perspective(camera.fov, canvas.width / canvas.height, near, far));
    const mv = new Float64Array(16);
    const queue = {opaque: [], lines: [], clear: [], top: []};
    (function collect(node, run) {
      for (const item of node.items) queue[place(item, run)].push([item, node, run]);
      for (const c of node.children) collect(c, run || runs.find((u) => u.node === c));
    })(scene, null);
    if (!grid) grid = gridLines();
    useLines(V, P, identity(), [0.82, 0.82, 0.8], 1, 0, grid.line, grid.count, gl.LINES);
    gl.useProgram(TRI.p);
    gl.uniformMatrix4fv(TRI.loc.u_p, false, P);
    for (const [item, node, run] of queue.opaque) triangles(item, node, run, V, mv);
    for (const [item, node, run] of queue.lines) {
      const colour = item.role === "desired" ? DESIRED : run.colour;
      const dash = item.role === "desired" ? 0.012 * camera.distance : 0;
      useLines(V, P, node.world, colour, item.role === "desired" ? 0.8 : run.alpha, dash, item.line, item.count, gl.LINE_STRIP);
    }
    gl.useProgram(TRI.p);
    gl.uniformMatrix4fv(TRI.loc.u_p, false, P);
    gl.depthMask(false);
    for (const [item, node, run] of queue.clear) triangles(item, node, run, V, mv);
    gl.depthMask(true);
    gl.depthFunc(gl.ALWAYS); // a sticking joint shows through whatever is in front of it
    for (const [item, node, run] of queue.top) triangles(item, node, run, V, mv);
    gl.depthFunc(gl.LEQUAL);
  }
  function place(item, run) {
    if (item.kind === "line") return "lines";
    if (item.role === "joint" && stuckAt(run, item.joint)) return "top";
    return run && run.alpha < 1 ? "clear" : "opaque";
  }
  function triangles(item, node, run, V, mv) {
    const g = item.gpu;
    if (!g) return;
    let colour = run.colour;
    if (item.role === "joint") colour = stuckAt(run, item.joint) ? STUCK : JOINT;
    else if (item.role === "base") colour = [0.55, 0.55, 0.55];
    else if (item.role === "desired") colour = DESIRED;
    gl.uniformMatrix4fv(TRI.loc.u_mv, false, new Float32Array(multiply(mv, V, node.world)));
    gl.uniform3fv(TRI.loc.u_colour, colour);
    gl.uniform1f(TRI.loc.u_alpha, run.alpha);
    gl.uniform1f(TRI.loc.u_flat, g.flat ? 1 : 0);
    gl.bindBuffer(gl.ARRAY_BUFFER, g.pos);
    gl.enableVertexAttribArray(TRI.loc.a_pos);
    gl.vertexAttribPointer(TRI.loc.a_pos, 3, gl.FLOAT, false, 0, 0);
    gl.bindBuffer(gl.ARRAY_BUFFER, g.nrm);
    gl.enableVertexAttribArray(TRI.loc.a_nrm);
    gl.vertexAttribPointer(TRI.loc.a_nrm, 3, gl.FLOAT, false, 0, 0);
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, g.idx);
    gl.drawElements(gl.TRIANGLES, g.count, g.type, 0);
  }
  function useLines(V, P, world, colour, alpha, dash, line, count, mode) {
    if (!line || count < 2) return;
    gl.useProgram(LINE.p);
    gl.uniformMatrix4fv(LINE.loc.u_p, false, P);
    gl.uniformMatrix4fv(LINE.loc.u_mv, false, new Float32Array(multiply(new Float64Array(16), V, world)));
    gl.uniform3fv(LINE.loc.u_colour, colour);
    gl.uniform1f(LINE.loc.u_alpha, alpha);
    gl.uniform1f(LINE.loc.u_dash, dash);
    gl.bindBuffer(gl.ARRAY_BUFFER, line.pos);
    gl.enableVertexAttribArray(LINE.loc.a_pos);
    gl.vertexAttribPointer(LINE.loc.a_pos, 3, gl.FLOAT, false, 0, 0);
    gl.bindBuffer(gl.ARRAY_BUFFER, line.dist);
    gl.enableVertexAttribArray(LINE.loc.a_dist);
    gl.vertexAttribPointer(LINE.loc.a_dist, 1, gl.FLOAT, false, 0, 0);
    gl.drawArrays(mode, 0, count);
    gl.disableVertexAttribArray(LINE.loc.a_dist);
  }

  // ------------------------------------------------------------------ controls
  const $ = (id) => document.getElementById(id);
  const playButton = $("play"), slider = $("slider"), timeLabel = $("time");
  const speedSelect = $("speed"), magnifyInput = $("magnify"), layoutSelect = $("layout");
  slider.min = String(tMin);
  slider.max = String(tMax);
  function updateTime() {
    slider.value = String(clock);
    const run = runs[0];
    timeLabel.textContent = "t = " + run.t[run.frame].toFixed(3) + " s";
  }
  function setPlaying(on) {
    playing = on;
    playButton.textContent = on ? "pause" : "play";
    if (on) {
      if (clock >= tMax) seek(tMin);
      let last = null;
      const tick = function (now) {
        if (!playing) return;
        if (last !== null) {
          seek(clock + speed * (now - last) / 1000);
          if (clock >= tMax) { setPlaying(false); return; }
        }
        last = now;
        requestAnimationFrame(tick);
      };
      requestAnimationFrame(tick);
    }
  }
  playButton.addEventListener("click", () => setPlaying(!playing));
  slider.addEventListener("input", function () { setPlaying(false); seek(parseFloat(slider.value)); });
  speedSelect.addEventListener("change", function () { speed = parseFloat(speedSelect.value) || 1; });
  magnifyInput.value = String(K);
  magnifyInput.addEventListener("change", function () {
    const v = parseFloat(magnifyInput.value);
    if (isFinite(v) && v >= 0) { setMagnify(v); seek(clock); legend(); } else magnifyInput.value = String(K);
  });
  if (!oneRobot) {
    layoutSelect.querySelector("option[value=ghost]").disabled = true;
    layoutSelect.title = "ghosts overlay runs of one robot";
  }
  layoutSelect.addEventListener("change", function () { setLayout(layoutSelect.value); grid = null; draw(); });
  document.addEventListener("keydown", function (e) {
    if (e.key === " " && e.target === document.body) { e.preventDefault(); setPlaying(!playing); }
  });
  // orbit camera: drag to rotate, shift- or right-drag to pan, wheel to zoom, double-click: home
  let drag = null;
  canvas.addEventListener("pointerdown", function (e) {
    drag = {x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2};
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener("pointermove", function (e) {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) {
      const s = camera.distance * 2 * Math.tan(camera.fov / 2) / Math.max(1, canvas.clientHeight);
      const a = camera.azimuth, el = camera.elevation;
      const right = [-Math.sin(a), Math.cos(a), 0];
      const up = [-Math.sin(el) * Math.cos(a), -Math.sin(el) * Math.sin(a), Math.cos(el)];
      for (let k = 0; k < 3; k++) camera.target[k] += s * (-dx * right[k] + dy * up[k]);
    } else {
      camera.azimuth -= 0.008 * dx;
      camera.elevation = Math.max(-1.55, Math.min(1.55, camera.elevation + 0.008 * dy));
    }
    draw();
  });
  const release = () => { drag = null; };
  canvas.addEventListener("pointerup", release);
  canvas.addEventListener("pointercancel", release);
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("wheel", function (e) {
    e.preventDefault();
    camera.distance *= Math.exp(0.0015 * Math.max(-300, Math.min(300, e.deltaY)));
    draw();
  }, {passive: false});
  canvas.addEventListener("dblclick", function () { if (home) Object.assign(camera, JSON.parse(home)); draw(); });
  window.addEventListener("resize", draw);

  function hex(c) { return "#" + c.map((x) => Math.round(255 * x).toString(16).padStart(2, "0")).join(""); }
  function span(cls, colour, text) {
    const s = document.createElement("span");
    s.className = cls;
    if (colour) { s.style.background = cls === "dash" ? "" : colour; s.style.borderColor = colour; }
    if (text) s.textContent = text;
    return s;
  }
  function legend() {
    const box = $("legend");
    box.textContent = "";
    const line = (parts) => { const d = document.createElement("div"); parts.forEach((p) => d.append(p)); box.append(d); return d; };
    runs.forEach(function (run) {
      const U = run.U, R = run.robot.R;
      const d = line([span("swatch", U.colour), U.name + ": " + U.controller + ", " + U.scenario + " (" + R.name + ")"]);
      d.className = "run";
      const s = document.createElement("div");
      s.className = "small";
      s.textContent = "largest tool error " + (1e3 * U.max_error).toPrecision(3) + " mm at " + U.tip +
        "; " + (R.source === "meshes" ? "URDF meshes" : "capsules");
      box.append(s);
    });
    line([span("dash", hex(DESIRED)), "desired path; actual drawn as desired + K (actual - desired), K = " + K]);
    line([span("dot", D.colours.stuck), "joint sticking (saved qd exactly 0)"]);
  }
  legend();

  // ------------------------------------------------------------------ test hooks
  window.tdetsmSeek = function (t) {
    setPlaying(false);
    seek(Number(t));
    render();
    return runs[0].t[runs[0].frame];
  };
  window.tdetsmLinkTransforms = function () {
    scene.update(null);
    const out = {};
    runs.forEach(function (run, i) {
      const links = {};
      for (const node of run.links) links[node.name] = Array.from(node.world);
      out[i] = links;
    });
    return out;
  };
  window.tdetsmInfo = function () {
    return {
      tdetsm: D.tdetsm, fps: D.fps, layout: layout, magnify: K, webgl: !!gl, littleEndian: littleEndian,
      time: clock, start: tMin, end: tMax, floor: floorZ,
      runs: runs.map(function (run) {
        const k = run.frame, R = run.robot.R;
        return {
          name: run.U.name, controller: run.U.controller, colour: run.U.colour, robot: R.name,
          geometry: R.source, links: R.links.map((L) => L.name), joints: R.joints.map((J) => J.name),
          frames: run.frames, frame: k, t: run.t[k], origin: Array.from(run.node.world),
          stuck: R.joints.map((J, j) => stuckAt(run, j)),
          tip: {desired: Array.from(run.desired.subarray(3 * k, 3 * k + 3)), actual: magnified(run, k)},
        };
      }),
    };
  };

  if (!littleEndian) {
    $("message").hidden = false;
    $("message").textContent = "This machine is big-endian: the replay's data cannot be read.";
  } else if (!gl) {
    $("message").hidden = false;
    $("message").textContent = "WebGL is not available in this browser: the 3-D view cannot be drawn.";
  }
  setLayout(layout);
  seek(tMin);
  render();
  window.tdetsmReady = true;
})();
