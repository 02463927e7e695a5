// The workcell in the 3D view (robot runs, issue 13): the table, the
// obstacles and each robot as a chain of links posed by forward kinematics
// of the frame's joint values, from WorkcellService.GetWorkcell (/api/workcell).
// Per link T_parent_link(q) = origin · motion(axis, q), the chain of
// RobotKinematics::LinkPoses (server/robot/kinematics.h); each link is a
// scene-graph node under the previous one, so the scene graph itself holds
// T_cell_link. The cell group sits at T_world_cell = fixture_pose⁻¹: frames
// give parts in the assembly's world frame, the workcell is in the cell frame.
import * as THREE from 'three';

const LINK_COLOR = 0xf08c1e;   // KUKA orange
const BASE_COLOR = 0x3a3f47;
const TABLE_COLOR = 0x6b5a45;
const OBSTACLE_COLOR = 0xc04040;
const FINGER_COLOR = 0x9aa3ad;

function vec(v) {
  return new THREE.Vector3((v && v.x) || 0, (v && v.y) || 0, (v && v.z) || 0);
}

function quat(p) {
  const o = (p && p.orientation) || { w: 1 };
  return new THREE.Quaternion(o.x || 0, o.y || 0, o.z || 0, o.w === undefined ? 1 : o.w);
}

function setPose(obj, p) {
  obj.position.copy(vec(p && p.position_m));
  obj.quaternion.copy(quat(p));
}

function meshGeometry(vertices, indices) {
  const pos = new Float32Array(vertices.length * 3);
  vertices.forEach((v, i) => { pos[3 * i] = v.x || 0; pos[3 * i + 1] = v.y || 0; pos[3 * i + 2] = v.z || 0; });
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
  if (indices.length) g.setIndex(indices);
  g.computeVertexNormals();
  return g;
}

// One robot: a group at T_cell_base, then one node per link.
class RobotView {
  constructor(info, spec) {
    this.name = info.name;
    this.root = new THREE.Group();
    this.root.name = `robot:${info.name}`;
    setPose(this.root, info.base_pose);
    this.links = [];
    let parent = this.root, moving = false;
    (info.links || []).forEach((l, i) => {
      moving ||= l.position_index >= 0;
      const node = i === 0 ? this.root : new THREE.Group();
      node.name = `link:${l.name}`;
      if (i > 0) parent.add(node);
      const verts = l.vertices_m || [];
      if (verts.length) {
        const mat = new THREE.MeshLambertMaterial({ color: moving ? LINK_COLOR : BASE_COLOR });
        node.add(new THREE.Mesh(meshGeometry(verts, l.indices || []), mat));
      }
      this.links.push({
        name: l.name,
        node,
        type: String(l.type || '').replace('CHAIN_JOINT_TYPE_', '').toLowerCase(),
        originP: vec(l.origin && l.origin.position_m),
        originQ: quat(l.origin),
        axis: vec(l.axis),
        index: l.position_index === undefined ? -1 : Number(l.position_index),
      });
      parent = node;
    });
    // The gripper's two fingers in the TCP frame (z: approach, y: closing),
    // as boxes at the commanded opening.
    const g = (spec && spec.gripper) || {};
    this.fingerLength = g.finger_length_m || 0.06;
    const fw = g.finger_width_m || 0.02;
    this.tcp = new THREE.Group();
    this.tcp.name = `tcp:${info.name}`;
    setPose(this.tcp, info.tcp_offset);
    parent.add(this.tcp);
    this.fingers = [-1, 1].map((side) => {
      const m = new THREE.Mesh(new THREE.BoxGeometry(fw, 0.008, this.fingerLength),
        new THREE.MeshLambertMaterial({ color: FINGER_COLOR }));
      m.userData.side = side;
      this.tcp.add(m);
      return m;
    });
    this.setGripper((g.stroke_m || 0.08) / 2);
    this.q = [];
    this.set({ q: (info.joints || []).map(() => 0) });
  }

  setGripper(width) {
    for (const f of this.fingers) f.position.set(0, f.userData.side * (width / 2 + 0.004), -this.fingerLength / 2);
  }

  // r: a frame's robot entry {robot, q, sample, gripper_m}.
  set(r) {
    const q = r.q || [];
    for (const l of this.links) {
      if (l.node === this.root) continue;
      l.node.position.copy(l.originP);
      l.node.quaternion.copy(l.originQ);
      if (l.index < 0 || l.index >= q.length) continue;
      if (l.type === 'revolute') {
        l.node.quaternion.multiply(new THREE.Quaternion().setFromAxisAngle(l.axis, q[l.index]));
      } else if (l.type === 'prismatic') {
        l.node.position.add(l.axis.clone().applyQuaternion(l.originQ).multiplyScalar(q[l.index]));
      }
    }
    if (r.gripper_m !== undefined && r.gripper_m > 0) this.setGripper(r.gripper_m);
    this.q = q.slice();
    this.sample = r.sample;
  }
}

export class WorkcellView {
  constructor(parent) {
    this.group = new THREE.Group();
    this.group.name = 'workcell';
    parent.add(this.group);
    this.name = null;
    this.robots = new Map();
  }

  clear() {
    this.group.clear();
    this.robots.clear();
    this.name = null;
    this.cell = null;
  }

  // info: WorkcellInfo as protobuf JSON.
  set(info) {
    this.clear();
    this.name = info.name;
    const spec = info.spec || {};
    // T_world_cell: the inverse of the fixture's pose in the cell.
    const fixture = new THREE.Matrix4().compose(vec(spec.fixture_pose && spec.fixture_pose.position_m),
      quat(spec.fixture_pose), new THREE.Vector3(1, 1, 1));
    this.cell = new THREE.Group();
    this.cell.name = 'cell';
    this.cell.matrixAutoUpdate = false;
    this.cell.matrix.copy(fixture).invert();
    this.group.add(this.cell);
    // The table, in the fixture frame (top at y = 0).
    const t = spec.table_half_extents_m;
    if (t && (t.x || t.z)) {
      const table = new THREE.Mesh(new THREE.BoxGeometry(2 * (t.x || 0), 2 * (t.y || 0), 2 * (t.z || 0)),
        new THREE.MeshLambertMaterial({ color: TABLE_COLOR, transparent: true, opacity: 0.55 }));
      table.name = 'table';
      table.position.set(0, -(t.y || 0), 0);
      table.renderOrder = -1;
      this.group.add(table);
    }
    this.obstacles = [];
    for (const o of spec.obstacles || []) {
      // Box obstacles are drawn; mesh obstacles' files stay on the server.
      if (!o.box_half_extents_m) {
        this.obstacles.push({ name: o.name, drawn: false });
        continue;
      }
      const h = o.box_half_extents_m;
      const m = new THREE.Mesh(new THREE.BoxGeometry(2 * (h.x || 0), 2 * (h.y || 0), 2 * (h.z || 0)),
        new THREE.MeshLambertMaterial({ color: OBSTACLE_COLOR, transparent: true, opacity: 0.6 }));
      m.name = `obstacle:${o.name}`;
      setPose(m, o.pose);
      this.cell.add(m);
      this.obstacles.push({ name: o.name, drawn: true });
    }
    const specs = new Map((spec.robots || []).map((r) => [r.name, r]));
    for (const r of info.robot_info || []) {
      const view = new RobotView(r, specs.get(r.name));
      this.cell.add(view.root);
      this.robots.set(r.name, view);
    }
  }

  apply(robots) {
    for (const r of robots || []) {
      const view = this.robots.get(r.robot);
      if (view) view.set(r);
    }
  }

  // TCP positions in the world, for the camera.
  tcpPositions() {
    return [...this.robots.values()].map((r) => r.tcp.getWorldPosition(new THREE.Vector3()));
  }

  // For tests: the table and the obstacles as drawn, boxes in the world
  // (centre, size), or drawn: false.
  objects() {
    this.group.updateMatrixWorld(true);
    const box = (m) => {
      const b = new THREE.Box3().setFromObject(m);
      return { center: b.getCenter(new THREE.Vector3()).toArray(), size: b.getSize(new THREE.Vector3()).toArray() };
    };
    const table = this.group.getObjectByName('table');
    return {
      table: table ? box(table) : null,
      obstacles: (this.obstacles || []).map((o) => {
        const m = o.drawn && this.cell.getObjectByName(`obstacle:${o.name}`);
        return m ? { name: o.name, drawn: true, ...box(m) } : { name: o.name, drawn: false };
      }),
    };
  }

  // For tests: per robot its joint values and each link's T_cell_link as 16
  // numbers, row-major, composed along the chain in doubles.
  snapshot() {
    this.group.updateMatrixWorld(true);
    const cellInv = this.cell ? this.cell.matrixWorld.clone().invert() : new THREE.Matrix4();
    return [...this.robots.values()].map((r) => ({
      robot: r.name,
      q: r.q,
      sample: r.sample,
      links: r.links.map((l) => ({
        name: l.name,
        T: new THREE.Matrix4().multiplyMatrices(cellInv, l.node.matrixWorld).transpose().toArray(),
      })),
    }));
  }
}
