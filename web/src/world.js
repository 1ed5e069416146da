// What does not move: the ground grid, the reference path, and for a planning scenario the
// obstacle map (one instanced box for all its cells), the popups (shown from their time on), the
// start, the goal, and every plan the leader made (the one in force drawn bold, earlier ones
// faded, later ones hidden until they take effect).
import * as THREE from "three";

const OBSTACLE = 0x7a7f8c;
const POPUP = 0xd23c3c;
const PLAN = 0x8e44ad;
const REF_PATH = 0x999999;

/** Decimated (x, y) polyline of two columns, at height z, as a THREE.Line. */
export function pathLine(xs, ys, z, colour, maxPoints = 4000, opacity = 1) {
  const n = xs.length;
  const step = Math.max(1, Math.ceil(n / maxPoints));
  const m = Math.ceil(n / step);
  const pos = new Float32Array(3 * m);
  for (let k = 0; k < m; k++) {
    const i = Math.min(k * step, n - 1);
    pos[3 * k] = xs[i];
    pos[3 * k + 1] = ys[i];
    pos[3 * k + 2] = z;
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.BufferAttribute(pos, 3));
  return new THREE.Line(
    g,
    new THREE.LineBasicMaterial({ color: colour, transparent: opacity < 1, opacity }),
  );
}

/** The ground: a 1 m grid under the bounding box `box` (THREE.Box3). */
export function ground(box) {
  const g = new THREE.Group();
  const cx = Math.round((box.min.x + box.max.x) / 2);
  const cy = Math.round((box.min.y + box.max.y) / 2);
  const size = 2 * Math.ceil(Math.max(box.max.x - box.min.x, box.max.y - box.min.y) / 2 + 2);
  const grid = new THREE.GridHelper(size, size, 0xc8c8c8, 0xe2e2e2);
  grid.rotation.x = Math.PI / 2;
  grid.position.set(cx, cy, 0);
  g.add(grid);
  const axes = new THREE.AxesHelper(0.5);
  axes.position.set(cx - size / 2, cy - size / 2, 0.001);
  g.add(axes);
  return g;
}

export class WorldView {
  /** @param world the packed world of a planning run, or null */
  constructor(world, zRef) {
    this.group = new THREE.Group();
    this.popups = [];
    this.plans = [];
    if (!world) return;
    const h = world.height;
    const cells = world.cells;
    if (cells.length) {
      const mesh = new THREE.InstancedMesh(
        new THREE.BoxGeometry(1, 1, 1),
        new THREE.MeshLambertMaterial({ color: OBSTACLE, transparent: true, opacity: 0.55 }),
        cells.length,
      );
      const m = new THREE.Matrix4();
      cells.forEach(([x0, y0, x1, y1], k) => {
        m.makeScale(x1 - x0, y1 - y0, h).setPosition((x0 + x1) / 2, (y0 + y1) / 2, h / 2);
        mesh.setMatrixAt(k, m);
      });
      this.group.add(mesh);
    }
    for (const p of world.popups) {
      const [x0, y0] = p.min;
      const [x1, y1] = p.max;
      const mesh = new THREE.Mesh(
        new THREE.BoxGeometry(x1 - x0, y1 - y0, h),
        new THREE.MeshLambertMaterial({ color: POPUP, transparent: true, opacity: 0.6 }),
      );
      mesh.position.set((x0 + x1) / 2, (y0 + y1) / 2, h / 2);
      mesh.visible = false;
      this.group.add(mesh);
      this.popups.push({ time: p.time, mesh });
    }
    for (const plan of world.plans) {
      const ref = plan.reference;
      const pos = new Float32Array(3 * ref.length);
      ref.forEach(([, x, y], k) => pos.set([x, y, zRef + 0.01], 3 * k));
      const g = new THREE.BufferGeometry();
      g.setAttribute("position", new THREE.BufferAttribute(pos, 3));
      const line = new THREE.Line(
        g,
        new THREE.LineBasicMaterial({ color: PLAN, transparent: true, opacity: 1 }),
      );
      line.visible = false;
      this.group.add(line);
      this.plans.push({ t: plan.t, line });
    }
    const ring = (x, y, r, colour) => {
      const mesh = new THREE.Mesh(
        new THREE.RingGeometry(Math.max(r - 0.04, 0.01), r, 48),
        new THREE.MeshBasicMaterial({ color: colour, side: THREE.DoubleSide }),
      );
      mesh.position.set(x, y, 0.005);
      this.group.add(mesh);
    };
    ring(world.start[0], world.start[1], 0.25, 0x2f7de1);
    ring(world.goal[0], world.goal[1], world.goal_tolerance, 0xdc1e1e);
  }

  /** Popups appear at their time; the plan in force is bold, earlier ones faded. */
  update(time) {
    for (const p of this.popups) p.mesh.visible = time >= p.time;
    const plans = this.plans;
    let current = -1;
    for (let k = 0; k < plans.length; k++) if (time >= plans[k].t) current = k;
    for (let k = 0; k < plans.length; k++) {
      plans[k].line.visible = k <= current || (current < 0 && k === 0);
      plans[k].line.material.opacity = k === current || current < 0 ? 1 : 0.3;
    }
  }
}

export { REF_PATH };
