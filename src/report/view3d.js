// zedi report: the 3-D view. Loads the embedded three.js module from a blob URL (the page works
// from file:// with no network), then draws the kept points, the reference and the missing
// voxels. World axes: x east, y up, z south (so north is -z); metres from the placed centre and
// base. Drag: orbit; shift-drag or right-drag: pan; wheel: zoom.
(async function () {
  const status = document.getElementById('v3-status');
  const say = (t) => { status.textContent = t; };
  let THREE;
  try {
    const src = document.getElementById('view3d-three').textContent;
    const url = URL.createObjectURL(new Blob([src], { type: 'text/javascript' }));
    THREE = await import(url);
  } catch (e) {
    say('3-D view unavailable: ' + e);
    document.body.dataset.view3d = 'failed';
    return;
  }
  const D = JSON.parse(document.getElementById('view3d-data').textContent);
  const bytes = (b64) => {
    const s = atob(b64);
    const a = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
    return a;
  };
  const u16 = (b64) => {
    const b = bytes(b64);
    const v = new DataView(b.buffer);
    const out = new Uint16Array(b.length / 2);
    for (let i = 0; i < out.length; i++) out[i] = v.getUint16(2 * i, true);
    return out;
  };
  const canvas = document.getElementById('view3d-canvas');
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    say('3-D view unavailable: this browser has no WebGL (' + e.message + ')');
    document.body.dataset.view3d = 'failed';
    return;
  }
  const fit = () => {
    const w = canvas.parentElement.clientWidth || 1100;
    const h = Math.round(Math.min(620, Math.max(380, w * 0.55)));
    renderer.setSize(w, h, true);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  };
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  const bg = 0xf3f3ee;
  renderer.setClearColor(bg);
  const scene = new THREE.Scene();
  scene.add(new THREE.AmbientLight(0xffffff, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.8);
  sun.position.set(-30, 60, 40);
  scene.add(sun);
  // Frame (u along the faces, v across) → world.
  const yaw = D.yaw_deg * Math.PI / 180;
  const cy = Math.cos(yaw), sy = Math.sin(yaw);
  const world = (u, v, z) => [cy * u - sy * v, z, -(sy * u + cy * v)];

  // The kept points.
  const n = D.count;
  const q = u16(D.pos);
  const pos = new Float32Array(3 * n);
  const span = [0, 1, 2].map((a) => (D.hi[a] - D.lo[a]) / 65535);
  for (let i = 0; i < n; i++) {
    const x = D.lo[0] + q[3 * i] * span[0];
    const y = D.lo[1] + q[3 * i + 1] * span[1];
    const z = D.lo[2] + q[3 * i + 2] * span[2];
    pos[3 * i] = x; pos[3 * i + 1] = z; pos[3 * i + 2] = -y;
  }
  const pg = new THREE.BufferGeometry();
  pg.setAttribute('position', new THREE.BufferAttribute(pos, 3));
  let col;
  if (D.rgb) {
    col = new THREE.BufferAttribute(bytes(D.rgb), 3, true);
  } else {
    // No colour in the file: shade by height.
    const c = new Float32Array(3 * n);
    const top = Math.max(1e-6, D.hi[2]);
    for (let i = 0; i < n; i++) {
      const t = Math.min(1, Math.max(0, pos[3 * i + 1] / top));
      c[3 * i] = 0.55 + 0.35 * t; c[3 * i + 1] = 0.5 + 0.3 * t; c[3 * i + 2] = 0.42 + 0.2 * t;
    }
    col = new THREE.BufferAttribute(c, 3);
  }
  pg.setAttribute('color', col);
  const points = new THREE.Points(pg, new THREE.PointsMaterial({
    size: D.point_size, vertexColors: true, sizeAttenuation: true,
  }));
  scene.add(points);

  // The reference: a translucent solid and its edges, tier by tier.
  const reference = new THREE.Group();
  const ring = (shape, w, z) => {
    let k, r, a0;
    if (shape === 'square') { k = 4; r = w / 2 * Math.SQRT2; a0 = Math.PI / 4; }
    else if (shape === 'octagon') { k = 8; r = w / 2 / Math.cos(Math.PI / 8); a0 = Math.PI / 8; }
    else { k = 48; r = w / 2; a0 = 0; }
    const out = [];
    for (let i = 0; i < k; i++) {
      const a = a0 + 2 * Math.PI * i / k;
      out.push(world(r * Math.cos(a), r * Math.sin(a), z));
    }
    return out;
  };
  const tri = [], lines = [];
  for (const t of D.tiers) {
    const b = ring(t.shape, t.w0, t.from), u = ring(t.shape, t.w1, t.to);
    const k = b.length;
    for (let i = 0; i < k; i++) {
      const j = (i + 1) % k;
      tri.push(...b[i], ...b[j], ...u[j], ...b[i], ...u[j], ...u[i]);
      lines.push(...b[i], ...b[j], ...u[i], ...u[j]);
      if (k <= 8 || i % 6 === 0) lines.push(...b[i], ...u[i]);
    }
  }
  const sg = new THREE.BufferGeometry();
  sg.setAttribute('position', new THREE.BufferAttribute(new Float32Array(tri), 3));
  reference.add(new THREE.Mesh(sg, new THREE.MeshBasicMaterial({
    color: 0x5b7fb3, transparent: true, opacity: 0.12, side: THREE.DoubleSide, depthWrite: false,
  })));
  const lg = new THREE.BufferGeometry();
  lg.setAttribute('position', new THREE.BufferAttribute(new Float32Array(lines), 3));
  reference.add(new THREE.LineSegments(lg, new THREE.LineBasicMaterial({ color: 0x2a4f86 })));
  scene.add(reference);

  // The missing volume: red voxels.
  const vq = u16(D.voxels);
  const nv = vq.length / 3;
  const vs = D.voxel_m;
  const box = new THREE.BoxGeometry(vs * 0.94, vs * 0.94, vs * 0.94);
  const missing = new THREE.InstancedMesh(box, new THREE.MeshLambertMaterial({
    color: 0xd7301f, transparent: true, opacity: 0.62, depthWrite: false,
  }), Math.max(1, nv));
  missing.count = nv;
  const m = new THREE.Matrix4(), rot = new THREE.Matrix4().makeRotationY(yaw);
  for (let i = 0; i < nv; i++) {
    const u = D.voxel_origin[0] + (vq[3 * i] + 0.5) * vs;
    const v = D.voxel_origin[1] + (vq[3 * i + 1] + 0.5) * vs;
    const z = D.voxel_origin[2] + (vq[3 * i + 2] + 0.5) * vs;
    const p = world(u, v, z);
    m.copy(rot).setPosition(p[0], p[1], p[2]);
    missing.setMatrixAt(i, m);
  }
  scene.add(missing);

  // Camera and controls (orbit about a target, pan, zoom).
  const height = Math.max(1, ...D.tiers.map((t) => t.to));
  const width = Math.max(1, ...D.tiers.map((t) => Math.max(t.w0, t.w1)));
  const camera = new THREE.PerspectiveCamera(35, 2, 0.05, 5000);
  const home = { theta: -0.6, phi: 1.2, dist: 2.3 * Math.max(height, width), target: [0, height * 0.42, 0] };
  let view;
  const place = () => {
    const t = view.target;
    camera.position.set(
      t[0] + view.dist * Math.sin(view.phi) * Math.sin(view.theta),
      t[1] + view.dist * Math.cos(view.phi),
      t[2] + view.dist * Math.sin(view.phi) * Math.cos(view.theta));
    camera.lookAt(t[0], t[1], t[2]);
  };
  const draw = () => { place(); renderer.render(scene, camera); };
  const reset = () => { view = { ...home, target: [...home.target] }; draw(); };
  let drag = null;
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey };
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener('pointerup', () => { drag = null; });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) {
      const s = view.dist / canvas.clientHeight;
      const right = new THREE.Vector3(), up = new THREE.Vector3();
      camera.matrixWorld.extractBasis(right, up, new THREE.Vector3());
      for (let a = 0; a < 3; a++) {
        view.target[a] += (-dx * right.getComponent(a) + dy * up.getComponent(a)) * s;
      }
    } else {
      view.theta -= dx * 0.008;
      view.phi = Math.min(Math.PI - 0.05, Math.max(0.05, view.phi - dy * 0.008));
    }
    draw();
  });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    view.dist = Math.min(50 * home.dist, Math.max(0.5, view.dist * Math.exp(e.deltaY * 0.001)));
    draw();
  }, { passive: false });
  for (const [id, layer] of [['v3-points', points], ['v3-reference', reference], ['v3-missing', missing]]) {
    document.getElementById(id).addEventListener('change', (e) => { layer.visible = e.target.checked; draw(); });
  }
  document.getElementById('v3-reset').addEventListener('click', reset);
  window.addEventListener('resize', () => { fit(); draw(); });
  fit();
  reset();

  // A pixel check for a headless browser (tools/report_screenshot.sh): how many of a grid of
  // pixels differ from the background.
  const gl = renderer.getContext();
  const px = new Uint8Array(4);
  let drawn = 0;
  for (let i = 1; i < 40; i++) {
    for (let j = 1; j < 40; j++) {
      gl.readPixels(Math.floor(gl.drawingBufferWidth * i / 40), Math.floor(gl.drawingBufferHeight * j / 40), 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
      if (Math.abs(px[0] - 0xf3) + Math.abs(px[1] - 0xf3) + Math.abs(px[2] - 0xee) > 24) drawn++;
    }
  }
  document.body.dataset.view3d = drawn > 0 ? 'drawn' : 'blank';
  document.body.dataset.view3dPixels = String(drawn);
  say(n.toLocaleString('en') + ' of the ' + D.seen.toLocaleString('en') + ' kept points, ' +
      nv.toLocaleString('en') + ' missing voxels of ' + vs.toFixed(2) + ' m. Drag to turn, shift-drag to move, wheel to zoom.');
})();
