// The 3D view: parts from the assembly's meshes, both hands as joints and
// bones, grasp outlines, per-finger contacts, merged bodies, guidance arrows
// a camera that follows the work, and a robot run's workcell (workcell.js).
// Poses are applied exactly as given
// (world frame, metres, quaternions w,x,y,z); interpolation is done by the
// caller (live.js), so a replayed tick shows the stored values untouched.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { WorkcellView } from './workcell.js';

export const HAND_COLORS = { left: 0xff8c1a, right: 0xd03cff, both: 0xffffff };
const CONTACT_COLOR = 0x7dff5a;
const BODY_BOX_COLOR = 0xbfc7d5;
const DIGITS = ['thumb', 'index', 'middle', 'ring', 'pinky'];

function srgb(r, g, b) {
  return new THREE.Color().setRGB(r / 255, g / 255, b / 255, THREE.SRGBColorSpace);
}

function toQuat(q) {
  return new THREE.Quaternion(q[1], q[2], q[3], q[0]);
}

function poseOf(p) {
  const pos = (p && p.position_m) || {};
  const o = (p && p.orientation) || { w: 1 };
  return {
    p: [pos.x || 0, pos.y || 0, pos.z || 0],
    q: [o.w === undefined ? 1 : o.w, o.x || 0, o.y || 0, o.z || 0],
  };
}

// An arrow as a shaft and a head, half transparent in the frame's colour.
class Arrow {
  constructor() {
    this.material = new THREE.MeshBasicMaterial({ transparent: true, depthWrite: false });
    this.shaft = new THREE.Mesh(new THREE.CylinderGeometry(1, 1, 1, 12), this.material);
    this.head = new THREE.Mesh(new THREE.ConeGeometry(1, 1, 16), this.material);
    this.group = new THREE.Group();
    this.group.add(this.shaft, this.head);
  }
  set(a) {
    const tail = new THREE.Vector3(...a.tail), head = new THREE.Vector3(...a.head);
    const dir = head.clone().sub(tail);
    const len = Math.max(dir.length(), 1e-6);
    const headLen = Math.min(0.02, len * 0.35), r = 0.002;
    this.group.position.copy(tail);
    this.group.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), dir.normalize());
    this.shaft.scale.set(r, len - headLen, r);
    this.shaft.position.set(0, (len - headLen) / 2, 0);
    this.head.scale.set(r * 3, headLen, r * 3);
    this.head.position.set(0, len - headLen / 2, 0);
    this.material.color.copy(srgb(a.rgba[0], a.rgba[1], a.rgba[2]));
    this.material.opacity = a.rgba[3];
    this.group.userData = { from: a.from, to: a.to, rgba: a.rgba };
  }
}

// One hand: 25 joints (5 per digit) and the bones between them, palm marker.
class HandView {
  constructor(side) {
    this.side = side;
    this.group = new THREE.Group();
    const color = HAND_COLORS[side];
    this.jointMat = new THREE.MeshLambertMaterial({ color });
    this.boneMats = DIGITS.map(() => new THREE.MeshLambertMaterial({ color: 0xe8d2c0 }));
    const sphere = new THREE.SphereGeometry(1, 10, 8), cyl = new THREE.CylinderGeometry(1, 1, 1, 8);
    this.joints = [];
    this.bones = [];
    for (let d = 0; d < 5; ++d) {
      for (let j = 0; j < 5; ++j) {
        const m = new THREE.Mesh(sphere, this.jointMat);
        this.joints.push(m);
        this.group.add(m);
      }
      for (let b = 0; b < 4; ++b) {
        const m = new THREE.Mesh(cyl, this.boneMats[d]);
        this.bones.push(m);
        this.group.add(m);
      }
    }
    this.palmMat = new THREE.MeshLambertMaterial({ color });
    this.palm = new THREE.Mesh(new THREE.SphereGeometry(0.012, 16, 12), this.palmMat);
    this.group.add(this.palm);
  }
  set(h) {
    const J = h.joints;
    const up = new THREE.Vector3(0, 1, 0);
    for (let d = 0; d < 5; ++d) {
      const w = (h.widths && h.widths[d]) || 0.016;
      const touching = h.contacts && h.contacts[DIGITS[d]] && h.contacts[DIGITS[d]].length > 0;
      this.boneMats[d].color.setHex(touching ? CONTACT_COLOR : 0xe8d2c0);
      this.boneMats[d].emissive.setHex(touching ? 0x2a6618 : 0x000000);
      for (let j = 0; j < 5; ++j) {
        const k = (d * 5 + j) * 3;
        const m = this.joints[d * 5 + j];
        m.position.set(J[k], J[k + 1], J[k + 2]);
        m.scale.setScalar(w * 0.26);
      }
      for (let b = 0; b < 4; ++b) {
        const a = this.joints[d * 5 + b].position, c = this.joints[d * 5 + b + 1].position;
        const dir = c.clone().sub(a);
        const len = dir.length();
        const m = this.bones[d * 4 + b];
        m.visible = len > 1e-5;
        if (!m.visible) continue;
        m.position.copy(a).addScaledVector(dir, 0.5);
        m.quaternion.setFromUnitVectors(up, dir.divideScalar(len));
        m.scale.set(w * 0.17, len, w * 0.17);
      }
    }
    this.palm.position.set(...h.palm);
    const palmTouch = h.contacts && h.contacts.palm && h.contacts.palm.length > 0;
    this.palmMat.color.setHex(palmTouch ? CONTACT_COLOR : HAND_COLORS[this.side]);
  }
}

export class SceneView {
  constructor(canvas) {
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x1d2127);
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.005, 50);
    this.camera.position.set(0.35, 0.35, 0.55);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.set(0, 0.05, 0);
    this.controls.enableDamping = false;
    this.follow = true;
    this.followDistance = 0.7;
    // The server's recommended view (issue 14), followed while the user has
    // not moved the camera since (a drag, a wheel zoom).
    this.recommended = null;
    this.userMoved = false;
    this.onUserMoved = null;
    this.controls.addEventListener('start', () => {
      if (!this.recommended || this.userMoved) return;
      this.userMoved = true;
      if (this.onUserMoved) this.onUserMoved();
    });
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(0.5, 1.5, 1.0);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(1.0, 20, 0x59606b, 0x393f48);
    this.scene.add(grid);
    this.partsGroup = new THREE.Group();
    this.arrowsGroup = new THREE.Group();
    this.bodiesGroup = new THREE.Group();
    this.scene.add(this.partsGroup, this.arrowsGroup, this.bodiesGroup);
    this.parts = new Map();  // instance -> {mesh, outline, cls}
    this.hands = { left: new HandView('left'), right: new HandView('right') };
    for (const h of Object.values(this.hands)) {
      h.group.visible = false;
      this.scene.add(h.group);
    }
    this.workcell = new WorkcellView(this.scene);
    this.arrows = [];
    this.bodyBoxes = [];
    this.assemblyName = null;
    this.resize();
    window.addEventListener('resize', () => this.resize());
  }

  resize() {
    const c = this.renderer.domElement;
    const w = c.clientWidth || 800, h = c.clientHeight || 600;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  // Builds one mesh per instance from its class's triangles and colour.
  setAssembly(asm) {
    for (const { mesh } of this.parts.values()) this.partsGroup.remove(mesh);
    this.parts.clear();
    this.assemblyName = asm.name || '';
    const classes = new Map((asm.classes || []).map((c) => [c.name, c]));
    const geoms = new Map();
    for (const inst of asm.instances || []) {
      const cls = classes.get(inst.part_class);
      if (!cls) continue;
      let g = geoms.get(cls.name);
      if (!g) {
        const v = cls.vertices_m || [];
        const pos = new Float32Array(v.length * 3);
        v.forEach((p, i) => { pos[3 * i] = p.x || 0; pos[3 * i + 1] = p.y || 0; pos[3 * i + 2] = p.z || 0; });
        g = new THREE.BufferGeometry();
        g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
        if (cls.indices && cls.indices.length) g.setIndex(cls.indices);
        g.computeVertexNormals();
        g = { geometry: g, edges: new THREE.EdgesGeometry(g, 30) };
        geoms.set(cls.name, g);
      }
      const c = cls.color || {};
      const color = srgb(c.r || 0, c.g || 0, c.b || 0);
      const mesh = new THREE.Mesh(g.geometry, new THREE.MeshLambertMaterial({ color, side: THREE.DoubleSide }));
      mesh.name = inst.name;
      const outline = new THREE.LineSegments(g.edges, new THREE.LineBasicMaterial({ color: 0xffffff }));
      outline.scale.setScalar(1.0);
      outline.visible = false;
      mesh.add(outline);
      const pose = poseOf(inst.initial_pose);
      mesh.position.set(...pose.p);
      mesh.quaternion.copy(toQuat(pose.q));
      this.partsGroup.add(mesh);
      this.parts.set(inst.name, { mesh, outline, rgb: [c.r || 0, c.g || 0, c.b || 0], grasped: 'none', body: inst.name });
    }
    this.frameAll();
  }

  // The workcell of a robot run (WorkcellInfo), or null for none.
  setWorkcell(info) {
    if (info) this.workcell.set(info);
    else this.workcell.clear();
    this.frameAll();
  }

  frameAll() {
    const box = new THREE.Box3().setFromObject(this.partsGroup);
    if (this.workcell.robots.size) box.union(new THREE.Box3().setFromObject(this.workcell.cell));
    if (box.isEmpty()) return;
    const center = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3()).length();
    this.followDistance = Math.max(0.25, size * 1.1);
    this.controls.target.copy(center);
    this.camera.position.copy(center).add(new THREE.Vector3(0.5, 0.55, 0.85).normalize().multiplyScalar(this.followDistance));
    this.camera.lookAt(center);
  }

  // Shows one state: frame in the compact format of docs/web-viewer.md.
  apply(frame) {
    const seen = new Set();
    const bodies = new Map();
    for (const p of frame.parts || []) {
      const part = this.parts.get(p.name);
      if (!part) continue;
      seen.add(p.name);
      part.mesh.position.set(p.p[0], p.p[1], p.p[2]);
      part.mesh.quaternion.set(p.q[1], p.q[2], p.q[3], p.q[0]);
      part.grasped = p.grasped || 'none';
      part.body = p.body || p.name;
      part.outline.visible = part.grasped !== 'none';
      if (part.outline.visible) part.outline.material.color.setHex(HAND_COLORS[part.grasped] || 0xffffff);
      if (!bodies.has(part.body)) bodies.set(part.body, []);
      bodies.get(part.body).push(part.mesh);
    }
    this.updateBodies(bodies);
    const present = { left: false, right: false };
    for (const h of frame.hands || []) {
      const view = this.hands[h.side];
      if (!view) continue;
      view.set(h);
      present[h.side] = true;
    }
    for (const [side, view] of Object.entries(this.hands)) view.group.visible = present[side];
    const arrows = frame.arrows || [];
    while (this.arrows.length < arrows.length) {
      const a = new Arrow();
      this.arrows.push(a);
      this.arrowsGroup.add(a.group);
    }
    this.arrows.forEach((a, i) => {
      a.group.visible = i < arrows.length;
      if (a.group.visible) a.set(arrows[i]);
    });
    this.workcell.apply(frame.robots);
    this.lastFrame = frame;
  }

  // Merged rigid bodies (parts that share a `body`) get one box around them.
  updateBodies(bodies) {
    let i = 0;
    for (const [body, meshes] of bodies) {
      if (meshes.length < 2) continue;
      if (i >= this.bodyBoxes.length) {
        const helper = new THREE.Box3Helper(new THREE.Box3(), BODY_BOX_COLOR);
        this.bodyBoxes.push(helper);
        this.bodiesGroup.add(helper);
      }
      const box = this.bodyBoxes[i++];
      box.box.makeEmpty();
      for (const m of meshes) box.box.expandByObject(m);
      box.box.expandByScalar(0.003);
      box.visible = true;
      box.userData = { body, members: meshes.map((m) => m.name) };
    }
    for (; i < this.bodyBoxes.length; ++i) this.bodyBoxes[i].visible = false;
  }

  // Camera follows the hands and the grasped parts (all parts when nothing is
  // held), moving in closer during fine motion: a held part moving slowly.
  updateCamera(dt) {
    if (!this.follow || !this.lastFrame) return;
    if (this.recommended) {
      if (!this.userMoved) this.followRecommended();
      return;
    }
    const pts = [];
    let held = false;
    for (const [, part] of this.parts)
      if (part.grasped !== 'none') { pts.push(part.mesh.position); held = true; }
    for (const h of Object.values(this.hands)) if (h.group.visible) pts.push(h.palm.position);
    if (this.workcell.robots.size) pts.push(...this.workcell.tcpPositions());
    if (!pts.length) for (const [, part] of this.parts) pts.push(part.mesh.position);
    if (!pts.length) return;
    const c = new THREE.Vector3();
    pts.forEach((p) => c.add(p));
    c.divideScalar(pts.length);
    let speed = Infinity;
    if (this.prevFocus && dt > 0) speed = c.distanceTo(this.prevFocus) / dt;
    this.prevFocus = c.clone();
    const fine = held && speed < 0.05;
    const want = fine ? Math.max(0.18, this.followDistance * 0.5) : this.followDistance;
    const k = 1 - Math.exp(-dt * 2.5);
    this.controls.target.lerp(c, k);
    const offset = this.camera.position.clone().sub(this.controls.target);
    const dist = offset.length();
    offset.multiplyScalar((dist + (want - dist) * k) / Math.max(dist, 1e-6));
    this.camera.position.copy(this.controls.target).add(offset);
    this.zoomedIn = fine;
  }

  // The server eases the view; the camera keeps its direction and takes the
  // target, distance and field of view as they come.
  followRecommended() {
    const v = this.recommended;
    this.controls.target.set(v.target[0], v.target[1], v.target[2]);
    const offset = this.camera.position.clone().sub(this.controls.target);
    if (offset.length() < 1e-6) offset.set(0.5, 0.55, 0.85);
    offset.normalize().multiplyScalar(v.distance);
    this.camera.position.copy(this.controls.target).add(offset);
    if (Math.abs(this.camera.fov - v.fov) > 1e-3) {
      this.camera.fov = v.fov;
      this.camera.updateProjectionMatrix();
    }
    this.zoomedIn = v.mode === 'POSITION';
  }

  resumeFollowing() { this.userMoved = false; }

  render(dt) {
    this.updateCamera(dt);
    this.controls.update();
    this.renderer.render(this.scene, this.camera);
  }

  // For tests and tools: what the scene graph holds now.
  partsSnapshot() {
    return [...this.parts.entries()].map(([name, { mesh, rgb, grasped, body, outline }]) => ({
      name,
      position: [mesh.position.x, mesh.position.y, mesh.position.z],
      quaternion: [mesh.quaternion.w, mesh.quaternion.x, mesh.quaternion.y, mesh.quaternion.z],
      visible: mesh.visible && mesh.parent === this.partsGroup,
      color: rgb,
      grasped,
      body,
      outline: outline.visible ? '#' + outline.material.color.getHexString() : null,
    }));
  }

  arrowsSnapshot() {
    return this.arrows.filter((a) => a.group.visible).map((a) => {
      const hex = a.material.color.getHex();
      return {
        from: a.group.userData.from,
        to: a.group.userData.to,
        color: [(hex >> 16) & 255, (hex >> 8) & 255, hex & 255],
        opacity: a.material.opacity,
        transparent: a.material.transparent,
      };
    });
  }

  robotsSnapshot() {
    return this.workcell.snapshot();
  }

  bodiesSnapshot() {
    return this.bodyBoxes.filter((b) => b.visible).map((b) => ({ body: b.userData.body, members: [...b.userData.members].sort() }));
  }

  handsSnapshot() {
    return Object.values(this.hands).filter((h) => h.group.visible).map((h) => ({
      side: h.side,
      palm: [h.palm.position.x, h.palm.position.y, h.palm.position.z],
      contacts: DIGITS.filter((d, i) => h.boneMats[i].color.getHex() === CONTACT_COLOR),
    }));
  }
}
