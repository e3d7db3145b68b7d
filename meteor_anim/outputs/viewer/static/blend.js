// meteor-anim viewer: poses as flat buffers, sampled from glTF clips and blended the way the
// game does (freeze), or by crossfade / inertialization.  No three.js scene code here.
import * as THREE from 'three';

// A "rig": the animated nodes of one loaded model, with their rest transforms.
export class Rig {
  constructor(root, clips) {
    this.nodes = [];
    this.index = new Map();
    const add = (obj) => {
      if (!this.index.has(obj.uuid)) { this.index.set(obj.uuid, this.nodes.length); this.nodes.push(obj); }
      return this.index.get(obj.uuid);
    };
    root.traverse((o) => { if (o.isBone || o.type === 'Object3D' || o.isGroup) add(o); });
    const n = this.nodes.length;
    this.restQ = new Float32Array(4 * n);
    this.restP = new Float32Array(3 * n);
    this.nodes.forEach((o, i) => { o.quaternion.toArray(this.restQ, 4 * i); o.position.toArray(this.restP, 3 * i); });
    // every clip's tracks as (node index, path, interpolant)
    this.samplers = clips.map((clip) => clip.tracks.map((track) => {
      const parsed = THREE.PropertyBinding.parseTrackName(track.name);
      const obj = THREE.PropertyBinding.findNode(root, parsed.nodeName);
      if (!obj || !this.index.has(obj.uuid)) return null;
      return { node: this.index.get(obj.uuid), path: parsed.propertyName, interp: track.createInterpolant() };
    }).filter(Boolean));
    this.keyTimes = clips.map((clip) => (clip.tracks.length ? Array.from(clip.tracks[0].times) : [0, clip.duration]));
  }

  // one more clip (an edited pose's animation, from a GLB of the same skeleton): its index
  addClip(root, clip) {
    this.samplers.push(clip.tracks.map((track) => {
      const parsed = THREE.PropertyBinding.parseTrackName(track.name);
      const obj = THREE.PropertyBinding.findNode(root, parsed.nodeName);
      if (!obj || !this.index.has(obj.uuid)) return null;
      return { node: this.index.get(obj.uuid), path: parsed.propertyName, interp: track.createInterpolant() };
    }).filter(Boolean));
    this.keyTimes.push(clip.tracks.length ? Array.from(clip.tracks[0].times) : [0, clip.duration]);
    return this.samplers.length - 1;
  }

  newPose() { return { q: new Float32Array(this.restQ), p: new Float32Array(this.restP) }; }

  copy(dst, src) { dst.q.set(src.q); dst.p.set(src.p); return dst; }

  // the local pose of clip `c` at clip time `t` into `out`
  sample(c, t, out) {
    out.q.set(this.restQ); out.p.set(this.restP);
    for (const s of this.samplers[c] || []) {
      const v = s.interp.evaluate(t);
      if (s.path === 'quaternion') out.q.set(v.subarray ? v.subarray(0, 4) : v.slice(0, 4), 4 * s.node);
      else if (s.path === 'position') out.p.set(v.subarray ? v.subarray(0, 3) : v.slice(0, 3), 3 * s.node);
    }
    return out;
  }

  apply(pose) {
    this.nodes.forEach((o, i) => { o.quaternion.fromArray(pose.q, 4 * i); o.position.fromArray(pose.p, 3 * i); });
  }
}

const qa = new THREE.Quaternion(), qb = new THREE.Quaternion(), qc = new THREE.Quaternion();

// out = a..b at weight w: rotations slerp (shortest arc), positions lerp
export function mix(a, b, w, out) {
  const n = a.q.length / 4;
  for (let i = 0; i < n; i++) {
    qa.fromArray(a.q, 4 * i); qb.fromArray(b.q, 4 * i);
    qa.slerp(qb, w).toArray(out.q, 4 * i);
  }
  for (let i = 0; i < a.p.length; i++) out.p[i] = a.p[i] + (b.p[i] - a.p[i]) * w;
  return out;
}

// Bollo's inertialization (GDC 2018), as meteor_anim.play.blend does it: the offset x0 >= 0
// and its rate v0 decay along a quintic that reaches 0 with zero velocity and acceleration at
// t1; a v0 away from zero is dropped, one towards zero may shorten t1; a0 clamped at 0.
export function bolloCoefficients(x0, v0, t1) {
  x0 = Math.max(x0, 0);
  v0 = Math.min(v0, 0);
  if (!(x0 > 1e-12)) v0 = 0;
  if (v0 < -1e-12) t1 = Math.min(t1, (-5 * x0) / v0);
  if (!(t1 >= 1e-6)) return [0, 0, 0, 0, 0, 0, 0];
  const t2 = t1 * t1, t3 = t2 * t1;
  const a0 = Math.max((-8 * v0 * t1 - 20 * x0) / t2, 0);
  const a = -(a0 * t2 + 6 * v0 * t1 + 12 * x0) / (2 * t3 * t2);
  const b = (3 * a0 * t2 + 16 * v0 * t1 + 30 * x0) / (2 * t2 * t2);
  const c = -(3 * a0 * t2 + 12 * v0 * t1 + 20 * x0) / (2 * t3);
  return [a, b, c, 0.5 * a0, v0, x0, t1];
}

export function bolloEval(c, t) {
  if (!(t < c[6])) return 0;
  return ((((c[0] * t + c[1]) * t + c[2]) * t + c[3]) * t + c[4]) * t + c[5];
}

// The offset from the new pose (`to`, at the switch) to the pose shown (`from`, with `prev`
// shown `dt` seconds before it, for the rate), per node: a rotation about a fixed axis and a
// translation along a fixed direction, each decayed by its own Bollo curve over `time`.
export class Inertializer {
  constructor(from, prev, dt, to, time) {
    const n = from.q.length / 4;
    this.axes = new Float32Array(3 * n);
    this.rot = [];
    this.dirs = new Float32Array(3 * n);
    this.pos = [];
    const a = new THREE.Quaternion(), p = new THREE.Quaternion(), t = new THREE.Quaternion();
    for (let i = 0; i < n; i++) {
      t.fromArray(to.q, 4 * i).invert();
      a.fromArray(from.q, 4 * i).multiply(t);               // offset = from * to^-1
      if (a.w < 0) a.set(-a.x, -a.y, -a.z, -a.w);
      const s = Math.hypot(a.x, a.y, a.z);
      const x0 = 2 * Math.atan2(s, a.w);
      const ax = s > 1e-9 ? [a.x / s, a.y / s, a.z / s] : [1, 0, 0];
      this.axes.set(ax, 3 * i);
      let v0 = 0;
      if (prev && dt > 0) {
        p.fromArray(prev.q, 4 * i).multiply(t);
        if (p.w < 0) p.set(-p.x, -p.y, -p.z, -p.w);
        const xp = 2 * Math.atan2(p.x * ax[0] + p.y * ax[1] + p.z * ax[2], p.w);   // twist about the axis
        v0 = (x0 - xp) / dt;
      }
      this.rot.push(bolloCoefficients(x0, v0, time));
      const d = [0, 1, 2].map((k) => from.p[3 * i + k] - to.p[3 * i + k]);
      const len = Math.hypot(d[0], d[1], d[2]);
      const dir = len > 1e-12 ? d.map((x) => x / len) : [0, 0, 0];
      this.dirs.set(dir, 3 * i);
      let pv = 0;
      if (prev && dt > 0) {
        const xp = [0, 1, 2].reduce((acc, k) => acc + (prev.p[3 * i + k] - to.p[3 * i + k]) * dir[k], 0);
        pv = (len - xp) / dt;
      }
      this.pos.push(bolloCoefficients(len, pv, time));
    }
  }

  // out = target with the offsets decayed to `elapsed` seconds after the switch
  apply(target, elapsed, out) {
    const n = target.q.length / 4;
    const axis = new THREE.Vector3();
    for (let i = 0; i < n; i++) {
      const x = bolloEval(this.rot[i], elapsed);
      qb.fromArray(target.q, 4 * i);
      if (x > 0) {
        axis.fromArray(this.axes, 3 * i);
        qc.setFromAxisAngle(axis, x).multiply(qb).normalize().toArray(out.q, 4 * i);
      } else {
        qb.toArray(out.q, 4 * i);
      }
      const d = bolloEval(this.pos[i], elapsed);
      for (let k = 0; k < 3; k++) out.p[3 * i + k] = target.p[3 * i + k] + this.dirs[3 * i + k] * d;
    }
    return out;
  }
}

export const MODES = ['freeze', 'crossfade', 'inertialize'];
