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

// out = target with the offset (from - to) at transition start added and decayed by `k` (1 -> 0)
export function addOffset(target, from, to, k, out) {
  const n = target.q.length / 4;
  for (let i = 0; i < n; i++) {
    qa.fromArray(from.q, 4 * i); qb.fromArray(to.q, 4 * i);
    qc.copy(qb).invert().premultiply(qa);          // offset = from * to^-1
    if (qc.w < 0) { qc.x = -qc.x; qc.y = -qc.y; qc.z = -qc.z; qc.w = -qc.w; }
    qc.slerp(qa.identity(), 1 - k);                 // decayed
    qb.fromArray(target.q, 4 * i);
    qc.multiply(qb).normalize().toArray(out.q, 4 * i);
  }
  for (let i = 0; i < target.p.length; i++) out.p[i] = target.p[i] + (from.p[i] - to.p[i]) * k;
  return out;
}

// quintic ease of an offset from 1 (w = 0) to 0 (w = 1) with zero slope at both ends
export function decay(w) {
  const x = Math.min(Math.max(w, 0), 1);
  return 1 - x * x * x * (10 - 15 * x + 6 * x * x);
}

export const MODES = ['freeze', 'crossfade', 'inertialize'];
