// render.js - the skeleton view: three.js (WebGL) when it loads, a 2D canvas fallback
// otherwise (no WebGL, or three.js not vendored yet), behind one small interface:
//
//   const v = await createView(canvas);      // v.kind: 'three' or '2d'
//   v.setPose(frame51, partColour, snap);     // one frame (17 x 3 floats, metres); snap:
//                                             // move the camera at once (scrubbing)
//   v.render();  v.resize();  v.clear();     // clear: no skeleton until the next setPose
//   v.draws                                   // poses drawn so far (the e2e test reads it)
//
// The camera orbits a target that follows the pelvis (clips travel metres); drag to orbit,
// wheel to zoom. Bones are cylinders and joints spheres coloured by the part of the output
// the frame belongs to (A's tail, transition, B's head).

import { PARENTS } from './motion.js';

export const COLOURS = { a: '#3b82f6', gap: '#f97316', b: '#22c55e', input: '#a1a1aa' };

function orbitControls(canvas, cam) {
  let drag = null;
  canvas.addEventListener('pointerdown', (e) => { drag = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
  canvas.addEventListener('pointerup', () => { drag = null; });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    cam.az -= (e.clientX - drag[0]) * 0.01;
    cam.el = Math.max(-0.2, Math.min(1.4, cam.el + (e.clientY - drag[1]) * 0.01));
    drag = [e.clientX, e.clientY];
  });
  canvas.addEventListener('wheel', (e) => { e.preventDefault(); cam.dist = Math.max(1, Math.min(20, cam.dist * (1 + e.deltaY * 0.001))); }, { passive: false });
}

class ThreeView {
  constructor(canvas, THREE) {
    this.kind = 'three';
    this.T = THREE;
    this.canvas = canvas;
    this.draws = 0;
    // A raised three-quarter view from far enough that a standing person and the floor around
    // them fit a short, wide panel (a 45 degree lens at 4 m sees 3.3 m top to bottom).
    this.cam = { az: 0.9, el: 0.5, dist: 4.0, target: new THREE.Vector3(0, 0.85, 0) };
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color('#111827');
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.05, 200);
    this.scene.add(new THREE.HemisphereLight('#ffffff', '#334155', 2.2));
    const sun = new THREE.DirectionalLight('#ffffff', 1.6);
    sun.position.set(3, 6, 4);
    this.scene.add(sun);
    this.grid = new THREE.Group();
    const floor = new THREE.Mesh(new THREE.CircleGeometry(12, 64), new THREE.MeshStandardMaterial({ color: '#1e293b', roughness: 1 }));
    floor.rotation.x = -Math.PI / 2;
    floor.position.y = -0.002;
    this.grid.add(floor, new THREE.GridHelper(24, 48, '#64748b', '#334155'));
    this.scene.add(this.grid);
    this.mats = {};
    for (const [k, c] of Object.entries(COLOURS)) this.mats[k] = new THREE.MeshStandardMaterial({ color: c, roughness: 0.5 });
    const bone = new THREE.CylinderGeometry(0.025, 0.025, 1, 10);
    bone.translate(0, 0.5, 0); // base at the origin, along +Y: scale.y = length
    const ball = new THREE.SphereGeometry(0.04, 14, 10);
    this.bones = [];
    this.joints = [];
    for (let j = 0; j < 17; j++) {
      const s = new THREE.Mesh(ball, this.mats.input);
      this.scene.add(s);
      this.joints.push(s);
      if (PARENTS[j] >= 0) {
        const b = new THREE.Mesh(bone, this.mats.input);
        b.userData.j = j;
        this.scene.add(b);
        this.bones.push(b);
      }
    }
    this.up = new THREE.Vector3(0, 1, 0);
    this.tmp = new THREE.Vector3();
    this.visible(false);
    orbitControls(canvas, this.cam);
    this.resize();
  }

  visible(on) { this.joints.forEach((m) => { m.visible = on; }); this.bones.forEach((m) => { m.visible = on; }); }

  clear() { this.visible(false); this.shown = false; }

  resize() {
    const w = this.canvas.clientWidth || 640, h = this.canvas.clientHeight || 400;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  setPose(p, part, snap = false) {
    const T = this.T, mat = this.mats[part] || this.mats.input;
    this.visible(true);
    this.shown = true;
    for (let j = 0; j < 17; j++) {
      this.joints[j].position.set(p[j * 3], p[j * 3 + 1], p[j * 3 + 2]);
      this.joints[j].material = mat;
    }
    for (const b of this.bones) {
      const j = b.userData.j, q = PARENTS[j];
      const from = this.joints[q].position, to = this.joints[j].position;
      this.tmp.subVectors(to, from);
      const len = this.tmp.length();
      b.position.copy(from);
      b.scale.set(1, Math.max(len, 1e-4), 1);
      if (len > 1e-6) b.quaternion.setFromUnitVectors(this.up, this.tmp.divideScalar(len));
      b.material = mat;
    }
    // follow the pelvis smoothly, on the ground plane
    const pel = this.joints[0].position;
    this.cam.target.lerp(new T.Vector3(pel.x, 0.85, pel.z), this.draws && !snap ? 0.3 : 1);
    this.shadowAt = [pel.x, pel.z];
    this.grid.position.set(Math.round(pel.x), 0, Math.round(pel.z));
    this.draws++;
  }

  render() {
    const c = this.cam;
    this.camera.position.set(c.target.x + c.dist * Math.cos(c.el) * Math.sin(c.az),
      c.target.y + c.dist * Math.sin(c.el), c.target.z + c.dist * Math.cos(c.el) * Math.cos(c.az));
    this.camera.lookAt(c.target);
    this.renderer.render(this.scene, this.camera);
  }
}

// Orthographic projection onto the camera's image plane, painter-sorted bones.
class FlatView {
  constructor(canvas) {
    this.kind = '2d';
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    this.draws = 0;
    this.pose = null;
    this.part = 'input';
    this.cam = { az: 0.9, el: 0.35, dist: 3.2, target: [0, 1, 0] };
    orbitControls(canvas, this.cam);
    this.resize();
  }

  clear() { this.pose = null; }

  resize() {
    this.canvas.width = this.canvas.clientWidth || 640;
    this.canvas.height = this.canvas.clientHeight || 400;
  }

  setPose(p, part, snap = false) {
    this.pose = p.slice(0, 51);
    this.part = part;
    const t = this.cam.target, k = this.draws && !snap ? 0.15 : 1;
    t[0] += (p[0] - t[0]) * k;
    t[2] += (p[2] - t[2]) * k;
    this.draws++;
  }

  render() {
    const { ctx, canvas, cam } = this;
    ctx.fillStyle = '#111827';
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    const s = Math.min(canvas.width, canvas.height) / (cam.dist * 0.8);
    const ca = Math.cos(cam.az), sa = Math.sin(cam.az), ce = Math.cos(cam.el), se = Math.sin(cam.el);
    const proj = (x, y, z) => {
      x -= cam.target[0]; y -= cam.target[1]; z -= cam.target[2];
      const xr = x * ca - z * sa, zr = x * sa + z * ca; // yaw
      const yr = y * ce - zr * se, depth = y * se + zr * ce; // pitch
      return [canvas.width / 2 + xr * s, canvas.height / 2 - yr * s, depth];
    };
    ctx.strokeStyle = '#334155';
    ctx.lineWidth = 1;
    for (let i = -10; i <= 10; i++) { // ground grid
      const gx = Math.round(cam.target[0]), gz = Math.round(cam.target[2]);
      let a = proj(gx + i * 0.5, 0, gz - 5), b = proj(gx + i * 0.5, 0, gz + 5);
      ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke();
      a = proj(gx - 5, 0, gz + i * 0.5); b = proj(gx + 5, 0, gz + i * 0.5);
      ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke();
    }
    if (!this.pose) return;
    const p = this.pose, pts = [];
    for (let j = 0; j < 17; j++) pts.push(proj(p[j * 3], p[j * 3 + 1], p[j * 3 + 2]));
    ctx.strokeStyle = COLOURS[this.part] || COLOURS.input;
    ctx.fillStyle = ctx.strokeStyle;
    ctx.lineWidth = 5;
    ctx.lineCap = 'round';
    for (let j = 1; j < 17; j++) {
      const a = pts[PARENTS[j]], b = pts[j];
      ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke();
    }
    for (const q of pts) { ctx.beginPath(); ctx.arc(q[0], q[1], 5, 0, 2 * Math.PI); ctx.fill(); }
  }
}

// three.js from the vendored build when present and WebGL works; else the 2D view.
export async function createView(canvas) {
  const why = [];
  try {
    const THREE = await import('./vendor/three/three.module.js');
    const probe = document.createElement('canvas');
    if (!probe.getContext('webgl2') && !probe.getContext('webgl')) throw new Error('WebGL is not available');
    return new ThreeView(canvas, THREE);
  } catch (e) {
    why.push(e.message || String(e));
  }
  const v = new FlatView(canvas);
  v.fallbackReason = why.join('; ');
  return v;
}
