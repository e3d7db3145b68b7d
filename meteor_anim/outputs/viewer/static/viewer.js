// meteor-anim viewer: every character of a folder, every pose, on the game's clock.
// The server sends the character list (/api/characters.json), each character's pose table
// (/api/pN.json: seconds of every window, loop, entry frames, blend times, all computed in
// Python) and its GLB (/models/pN.glb).  This script plays them; window.meteorViewer is the
// contract for tests and scripts (docs/viewer.md).
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { Rig, mix, Inertializer, MODES } from '/blend.js';
import { Timeline } from '/timeline.js';
import { initEditor } from '/editor.js';

const $ = (id) => document.getElementById(id);
const ui = {
  status: $('status'), character: $('character'), search: $('search'), poses: $('poses'), stage: $('stage'),
  mode: $('mode'), blendtime: $('blendtime'), rootmotion: $('rootmotion'), skeleton: $('skeleton'),
  wireframe: $('wireframe'), lod: $('lod'), shot: $('shot'), tip: $('tip'), play: $('play'), back: $('back'),
  fwd: $('fwd'), speed: $('speed'), loop: $('loop'), scrub: $('scrub'), clock: $('clock'), weapon: $('weapon'),
  trail: $('trail'), hitboxes: $('hitboxes'),
  playableOnly: $('playableonly'), poseCount: $('posecount'), charNote: $('charnote'),
};
const BACKGROUND = 0x282c34;

// scene ------------------------------------------------------------------------------------
const renderer = new THREE.WebGLRenderer({ antialias: true });
renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
renderer.shadowMap.enabled = true;
renderer.shadowMap.type = THREE.PCFShadowMap;
ui.stage.prepend(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(BACKGROUND);
scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 2.0));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.castShadow = true;
sun.shadow.mapSize.set(1024, 1024);
sun.shadow.radius = 4;
scene.add(sun, sun.target);
const grid = new THREE.GridHelper(20, 40, 0x5a5f66, 0x3a3f46);
scene.add(grid);
const ground = new THREE.Mesh(new THREE.PlaneGeometry(40, 40), new THREE.ShadowMaterial({ opacity: 0.3 }));
ground.rotation.x = -Math.PI / 2;
ground.receiveShadow = true;
scene.add(ground);
const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 1000);
const controls = new OrbitControls(camera, renderer.domElement);
const holder = new THREE.Group();     // carries root motion; the model sits inside
scene.add(holder);
const timeline = new Timeline($('tracks'));

function resize() {
  const w = ui.stage.clientWidth || 1, h = ui.stage.clientHeight || 1;
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
}
new ResizeObserver(resize).observe(ui.stage);

// state --------------------------------------------------------------------------------------
const S = {
  listing: null, character: null, table: null, rows: new Map(), lod: null, weapon: null, weaponObj: [], object: null,
  model: null, rig: null, clips: [], skeletonHelper: null, markers: [], height: 1,
  row: null, clip: -1, t: 0, speed: 1, playing: true, blend: null, last: performance.now(),
  offset: new THREE.Vector3(), rootH: new THREE.Vector2(), rootNode: -1, rootRest: new THREE.Vector3(),
  pose: null, tmpA: null, tmpB: null, loading: null, errors: [],
  prevPose: null, prevDt: 0, shownAt: undefined,
  editing: false, editedClips: new Map(),   // view --edit: edited poses' clips, by pose id
};
let editor = null;

function setStatus(text, error = false) {
  ui.status.textContent = text;
  ui.status.classList.toggle('error', error);
}

// the clock ----------------------------------------------------------------------------------
function loopOf(row) { return row && row.loop && ui.loop.checked ? [row.loop.start_time, row.loop.end_time] : null; }

function rootAt(c, t) {
  // horizontal (x, z) position of d_base in clip c at time t
  const out = new THREE.Vector2(S.rootRest.x, S.rootRest.z);
  if (S.rootNode < 0) return out;
  for (const s of S.rig.samplers[c] || []) {
    if (s.node === S.rootNode && s.path === 'position') { const v = s.interp.evaluate(t); out.set(v[0], v[2]); }
  }
  return out;
}

// one pose clock step: the game's loop (wrap to LoopStart, overshoot dropped) or the end
function step(row, c, t, dt, moveRoot) {
  if (!row) return t;
  let nt = t + dt;
  const lp = loopOf(row);
  if (lp && lp[1] > lp[0] && nt >= lp[1]) {
    if (moveRoot) S.offset.add(v3(rootAt(c, lp[1]).sub(rootAt(c, lp[0]))));
    nt = lp[0];
  } else if (lp && lp[1] <= lp[0] && nt >= lp[0]) {
    nt = lp[0];                                           // LoopStart == LoopEnd: a hold
  } else if (nt >= row.duration) {
    if (ui.loop.checked && !row.loop) {                   // repeat a pose that does not loop
      if (moveRoot) S.offset.add(v3(rootAt(c, row.duration).sub(rootAt(c, 0))));
      nt = 0;
    } else {
      nt = row.duration;
      if (moveRoot) S.playing = false;
    }
  }
  return nt;
}
const v3 = (v2) => new THREE.Vector3(v2.x, 0, v2.y);

function advance(now) {
  const dt = S.playing ? ((now - S.last) / 1000) * S.speed : 0;
  S.last = now;
  if (!S.row || dt <= 0) return;
  const b = S.blend;
  if (b) {
    b.elapsed += dt;
    if (b.mode === 'crossfade') b.fromT = step(b.fromRow, b.fromClip, b.fromT, dt, false);
    if (b.mode !== 'freeze') S.t = step(S.row, S.clip, S.t, dt, true);
    if (b.elapsed >= b.time) {
      const rest = b.elapsed - b.time;
      S.blend = null;
      if (b.mode === 'freeze') S.t = step(S.row, S.clip, S.t, rest, true);
    }
  } else {
    S.t = step(S.row, S.clip, S.t, dt, true);
  }
}

function blendWeight() { return S.blend ? Math.min(Math.max(S.blend.elapsed / S.blend.time, 0), 1) : 0; }

function pose() {
  const rig = S.rig;
  if (!rig) return;                 // an object shown alone has no rig
  if (S.shownAt !== S.last) {     // keep the pose shown before this one: inertialization's rate
    if (S.shownAt !== undefined) { rig.copy(S.prevPose, S.pose); S.prevDt = ((S.last - S.shownAt) / 1000) * S.speed; }
    S.shownAt = S.last;
  }
  rig.sample(S.clip, S.t, S.tmpB);
  const target = S.tmpB;
  const b = S.blend;
  if (!b) rig.copy(S.pose, target);
  else if (b.mode === 'freeze') mix(b.snapshot, target, blendWeight(), S.pose);
  else if (b.mode === 'crossfade') mix(rig.sample(b.fromClip, b.fromT, S.tmpA), target, blendWeight(), S.pose);
  else b.inert.apply(target, b.elapsed, S.pose);
  // root motion: d_base's travel moves the holder (from the target pose only, so nothing
  // moves the character during a freeze), the skeleton keeps d_base over the origin
  if (S.rootNode >= 0) {
    const i = 3 * S.rootNode;
    S.rootH.set(target.p[i], target.p[i + 2]);
    S.pose.p[i] = S.rootRest.x;
    S.pose.p[i + 2] = S.rootRest.z;
  }
  rig.apply(S.pose);
  const before = holder.position.clone();
  if (ui.rootmotion.checked) holder.position.set(S.offset.x + S.rootH.x - S.rootRest.x, 0, S.offset.z + S.rootH.y - S.rootRest.z);
  else holder.position.set(0, 0, 0);
  const moved = holder.position.clone().sub(before);
  if (moved.lengthSq() > 0) { camera.position.add(moved); controls.target.add(moved); }
}

// playing poses ------------------------------------------------------------------------------
function playable(row) { return row && row.shown && row.animation != null; }

function play(id, opts = {}) {
  const row = S.rows.get(Number(id));
  if (!row) throw new Error(`character ${S.character} has no pose ${id}`);
  if (!playable(row)) throw new Error(`pose ${id} cannot play: ${row.why || 'not exported'}`);
  advance(performance.now());
  const mode = opts.mode || ui.mode.value || 'freeze';
  if (!MODES.includes(mode)) throw new Error(`unknown blend mode ${mode}; expected one of ${MODES.join(', ')}`);
  const prev = S.row;
  const afterAttack = !!(prev && prev.is_attack);
  const entry = (afterAttack ? row.entry_after_attack : row.entry) || { time: 0 };
  let time = opts.blend;
  if (time == null && ui.blendtime.value !== '') time = Number(ui.blendtime.value);
  if (time == null) {          // the game's rule, from the server: as at the outgoing pose's natural end
    time = !prev || prev.id === row.id ? 0 : prev.blend_out.natural_end;
  }
  if (!(Number.isFinite(time) && time >= 0)) throw new Error(`blend time must be a number >= 0, not ${time}`);
  const c = row.animation;
  const start = time > 0.01 ? entry.time : 0;     // blend 0: the pose starts at Start
  // keep the character where it stands: the new pose's d_base travel starts from here
  if (S.rig && S.rootNode >= 0) S.offset.add(v3(S.rootH.clone().sub(rootAt(c, start))));
  if (time > 0.01 && S.rig && prev) {
    const b = { mode, time, elapsed: 0, snapshot: S.rig.copy(S.rig.newPose(), S.pose) };
    if (mode === 'crossfade') Object.assign(b, { fromRow: prev, fromClip: S.clip, fromT: S.t });
    if (mode === 'inertialize') {
      b.inert = new Inertializer(S.pose, S.prevPose, S.prevDt, S.rig.sample(c, start, S.rig.newPose()), time);
    }
    S.blend = b;
  } else {
    S.blend = null;
  }
  S.row = row;
  S.clip = c;
  S.t = start;
  S.playing = true;
  S.last = performance.now();
  timeline.show(row, S.editing);
  ui.scrub.max = String(row.duration || 0);
  markCurrent();
  setStatus(`p${S.character} pose ${row.id} ${row.name || ''}: ${row.duration.toFixed(3)} s`
    + (row.loop ? `, game loop ${row.loop.start_time.toFixed(3)}-${row.loop.end_time.toFixed(3)} s` : '')
    + (S.blend ? `, ${mode} over ${time.toFixed(2)} s from ${entry.frame != null ? 'entry frame ' + entry.frame : 'the start'}` : ''));
  return state();
}

function state() {
  advance(performance.now());
  return {
    character: S.character, pose: S.row ? S.row.id : null, time: S.t, speed: S.speed, playing: S.playing,
    blending: !!S.blend, blend_weight: blendWeight(), weapon: S.weapon ?? null, object: S.object ?? null,
    ...(editor ? { dirty: editor.dirty() } : {}),
  };
}

function seek(seconds) {
  if (!S.row) return state();
  const x = Number(seconds);
  if (!Number.isFinite(x)) throw new Error(`seek: not a number: ${seconds}`);
  advance(performance.now());
  S.blend = null;
  S.t = Math.min(Math.max(x, 0), S.row.duration);
  S.last = performance.now();
  return state();
}

function stepFrame(dir) {
  if (!S.row || !S.rig) return;
  pause();
  const times = S.rig.keyTimes[S.clip];
  const eps = 1e-6;
  let t = S.t;
  if (dir > 0) t = times.find((k) => k > S.t + eps) ?? S.row.duration;
  else t = [...times].reverse().find((k) => k < S.t - eps) ?? 0;
  seek(t);
}

function pause() { advance(performance.now()); S.playing = false; updateButtons(); return state(); }
function resume() {
  advance(performance.now());
  if (S.row && !S.row.loop && S.t >= S.row.duration) S.t = 0;
  S.playing = true; S.last = performance.now(); updateButtons(); return state();
}
function setSpeed(x) {
  const v = Number(x);
  if (!(Number.isFinite(v) && v >= 0 && v <= 16)) throw new Error(`speed must be between 0 and 16, not ${x}`);
  advance(performance.now());
  S.speed = v;
  return state();
}
function updateButtons() { ui.play.textContent = S.playing ? 'pause' : 'play'; }

// characters, models -------------------------------------------------------------------------
async function getJSON(url) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: ${r.status} ${(await r.text()).trim()}`);
  return r.json();
}

function disposeModel() {
  disposeWeapon();
  if (!S.model) return;
  holder.remove(S.model);
  if (S.skeletonHelper) { scene.remove(S.skeletonHelper); S.skeletonHelper.dispose(); S.skeletonHelper = null; }
  S.model.traverse((o) => {
    if (o.geometry) o.geometry.dispose();
    for (const m of [].concat(o.material || [])) { for (const k in m) if (m[k] && m[k].isTexture) m[k].dispose(); m.dispose(); }
  });
  S.model = null;
}

async function loadModel(url) {
  const gltf = await new GLTFLoader().loadAsync(url);
  disposeModel();
  const model = gltf.scene;
  model.traverse((o) => { if (o.isMesh) { o.castShadow = true; o.frustumCulled = false; } });
  holder.add(model);
  S.model = model;
  S.clips = gltf.animations;
  S.rig = new Rig(model, S.clips);
  S.pose = S.rig.newPose(); S.tmpA = S.rig.newPose(); S.tmpB = S.rig.newPose();
  S.prevPose = S.rig.newPose(); S.prevDt = 0; S.shownAt = undefined;
  for (const [id, clip] of S.editedClips) {        // edited poses keep their new clocks
    const r = S.rows.get(id);
    if (r) r.animation = S.rig.addClip(model, clip);
  }
  S.rootNode = S.rig.nodes.findIndex((o) => o.name === 'd_base');
  if (S.rootNode >= 0) S.rootRest.copy(S.rig.nodes[S.rootNode].position);
  buildOverlays();
  applyWireframe();
}

function frameCamera() {
  const box = meshBox(false);
  const size = box.getSize(new THREE.Vector3());
  const centre = box.getCenter(new THREE.Vector3());
  S.height = Math.max(S.object ? Math.max(size.x, size.y, size.z) : size.y, 0.1);   // an object: its widest side
  controls.target.copy(centre);
  camera.position.copy(centre).add(new THREE.Vector3(S.height * 0.35, S.height * 0.15, S.height * 2.6));
  camera.near = S.height / 100; camera.far = S.height * 200; camera.updateProjectionMatrix();
  controls.update();
  sun.position.copy(centre).add(new THREE.Vector3(S.height * 1.5, S.height * 3, S.height * 2));
  sun.target.position.copy(centre);
  const cam = sun.shadow.camera;
  cam.left = cam.bottom = -S.height * 3; cam.right = cam.top = S.height * 3; cam.far = S.height * 12;
  cam.updateProjectionMatrix();
  grid.scale.setScalar(Math.max(S.height / 1.8, 0.05));
  ground.scale.setScalar(Math.max(S.height / 1.8, 0.05));
}

async function select(number) {
  const n = Number(number);
  if (!S.listing.characters.some((c) => c.number === n)) throw new Error(`no character ${number} in this folder`);
  const job = (async () => {
    setStatus(`p${n}: exporting and loading (first time only)...`);
    const table = await getJSON(`/api/p${n}.json`);
    const entry = S.listing.characters.find((c) => c.number === n);
    S.lod = S.listing.options.lod || (entry.lods[0] ?? null);
    fillLods(entry.lods);
    await loadModel(S.lod && S.lod !== table.lod ? `/models/p${n}_${S.lod}.glb` : table.glb);
    S.character = n; S.table = table; S.object = null;
    fillWeapons(table);
    await setWeapon(table.weapon);             // the character's own weapon first (none when it has none)
    S.rows = new Map(table.poses.map((r) => [r.id, r]));
    S.editedClips.clear();
    S.row = null; S.blend = null; S.offset.set(0, 0, 0); S.rootH.set(S.rootRest.x, S.rootRest.z);
    ui.character.value = String(n);
    ui.charNote.hidden = !entry.missing.length;
    ui.charNote.textContent = entry.missing.length ? `missing: ${entry.missing.join('; ')}` : '';
    fillPoseList();
    const first = table.poses.find((r) => r.id === 0 && playable(r)) || table.poses.find(playable);
    S.rig.apply(S.pose);
    if (first) play(first.id, { blend: 0 });
    else { timeline.show(null); setStatus(`p${n}: no pose can play (${table.warnings.join('; ') || 'no pose table'})`); }
    pose();
    frameCamera();
    for (const w of table.warnings) console.info(`p${n}: ${w}`);
    return state();
  })();
  S.loading = job;
  return job;
}

// weapons (issue 23): a weapon GLB per model (/models/weapons/NAME.glb, groups weapon_R /
// weapon_L) hung under the hand bones in a holder turned by the table's weapon_offsets (the
// remake's holder: world identity at the .bnc rest pose, docs/weapons.md)
function disposeWeapon() {
  for (const h of S.weaponObj || []) {
    if (h.parent) h.parent.remove(h);
    h.traverse((o) => {
      if (o.geometry) o.geometry.dispose();
      for (const m of [].concat(o.material || [])) { for (const k in m) if (m[k] && m[k].isTexture) m[k].dispose(); m.dispose(); }
    });
  }
  S.weaponObj = [];
}

function fillWeapons(table) {
  ui.weapon.innerHTML = '';
  const none = document.createElement('option'); none.value = ''; none.textContent = '(none)'; ui.weapon.appendChild(none);
  for (const w of table.weapons || []) {
    const o = document.createElement('option'); o.value = w; o.textContent = w + (w === table.weapon ? ' (own)' : '');
    ui.weapon.appendChild(o);
  }
}

async function setWeapon(name) {
  const want = name == null || name === '' ? null : String(name);
  if (want !== null && !(S.table && (S.table.weapons || []).includes(want))) {
    throw new Error(`no weapon ${name} in this folder (weapons(): ${(S.table && S.table.weapons || []).join(', ') || 'none'})`);
  }
  const gltf = want === null ? null : await new GLTFLoader().loadAsync(`/models/weapons/${want}.glb`);
  disposeWeapon();
  if (gltf) {
    for (const side of ['R', 'L']) {
      const group = gltf.scene.getObjectByName(`weapon_${side}`);
      const hand = S.model && S.model.getObjectByName(`d_wpn${side}`);
      const q = S.table.weapon_offsets && S.table.weapon_offsets[side];
      if (!group || !hand || !q) continue;
      const h = new THREE.Group();
      h.name = `weapon_${side}_holder`;
      h.quaternion.set(q[0], q[1], q[2], q[3]);
      h.add(group);
      group.traverse((o) => { if (o.isMesh) { o.castShadow = true; o.frustumCulled = false; } });
      hand.add(h);
      S.weaponObj.push(h);
    }
  }
  S.weapon = want;
  ui.weapon.value = want === null ? '' : want;
  applyWireframe();
  return state();
}

// a scene object (or weapon) on its own (meteor-anim view BBox01.gmb): no character, no clock
async function showObject(name) {
  const kind = S.listing.object && S.listing.object.object === name ? S.listing.object.kind
    : (S.listing.objects || []).includes(name) ? 'objects' : null;
  if (!kind) throw new Error(`no object ${name} in this folder (objects(): ${(S.listing.objects || []).join(', ') || 'none'})`);
  const gltf = await new GLTFLoader().loadAsync(`/models/${kind}/${name}.glb`);
  disposeModel();
  const model = gltf.scene;
  model.traverse((o) => { if (o.isMesh) { o.castShadow = true; o.frustumCulled = false; } });
  holder.add(model);
  S.model = model; S.rig = null; S.row = null; S.table = null; S.markers = []; S.object = name;
  S.offset.set(0, 0, 0);
  frameCamera();
  applyWireframe();
  timeline.show(null);
  let tris = 0;
  model.traverse((o) => { if (o.isMesh && o.geometry.index) tris += o.geometry.index.count / 3; });
  setStatus(`${name}: ${tris} triangles (hidden helpers not drawn)`);
  return state();
}

// trails and hit boxes (issue 23) ---------------------------------------------------------
// the trail: WeaponTrail's ribbon through each hand's d_wpn?S / d_wpn?E, a point per frame
// while the pose's last Drag window is open, each living Drag.time s of the pose clock, in the
// Drag colour at alpha 0.5 (docs/weapons.md); hit boxes: the weapon's (visible=0 / ...Box
// parts) while an Attack window naming "weapon" is open
const trailMat = new THREE.MeshBasicMaterial({ transparent: true, opacity: 0.5, side: THREE.DoubleSide, depthWrite: false });
const trailMesh = new THREE.Mesh(new THREE.BufferGeometry(), trailMat);
trailMesh.frustumCulled = false;
trailMesh.renderOrder = 5;
scene.add(trailMesh);
const hitHelpers = [];

function weaponParts(kind) {
  const out = [];
  for (const h of S.weaponObj || []) h.traverse((o) => { if (o.userData && o.userData.kind === kind) out.push(o); });
  return out;
}

function trailEnds() {
  const dummies = weaponParts('weapon_dummy');
  const find = (end) => dummies.find((o) => o.name.toLowerCase().endsWith(end));
  return ['r', 'l'].map((s) => [find(`d_wpn${s}s`), find(`d_wpn${s}e`)]).filter(([a, b]) => a && b);
}

function clearTrail() { S.trail = []; trailMesh.geometry.dispose(); trailMesh.geometry = new THREE.BufferGeometry(); S.trailVerts = 0; }

function updateTrail() {
  const rows = S.row && S.row.drags ? S.row.drags : [];
  const d = rows.length ? rows[rows.length - 1] : null;
  if (!ui.trail.checked || !d || d.start_time == null || !(S.weaponObj || []).length) { if (S.trailVerts) clearTrail(); return; }
  const t = S.t;
  if (S.trailPose !== S.row.id || t < (S.trailT ?? -1) - 1e-9) clearTrail();     // a new pose, a loop or a seek back
  S.trailPose = S.row.id; S.trailT = t;
  const ends = trailEnds();
  if (!S.trail || S.trail.length !== ends.length) S.trail = ends.map(() => []);
  if (t >= d.start_time - 1e-9 && t <= d.end_time + 1e-9) {
    S.model.updateMatrixWorld(true);
    ends.forEach(([a, b], i) => {
      const pts = S.trail[i];
      const last = pts[pts.length - 1];
      const p = { t, a: a.getWorldPosition(new THREE.Vector3()), b: b.getWorldPosition(new THREE.Vector3()) };
      if (last && Math.abs(last.t - t) < 1e-9) pts[pts.length - 1] = p; else pts.push(p);
    });
  }
  const life = Number(d.time) || 0;
  const pos = [], idx = [];
  for (const pts of S.trail) {
    while (pts.length && t - pts[0].t >= life) pts.shift();
    const base = pos.length / 3;
    pts.forEach((p, n) => {
      pos.push(p.a.x, p.a.y, p.a.z, p.b.x, p.b.y, p.b.z);
      if (n > 0) { const a = base + 2 * (n - 1), c = base + 2 * n; idx.push(a, a + 1, c, c + 1, c, a + 1); }
    });
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
  g.setIndex(idx);
  trailMesh.geometry.dispose();
  trailMesh.geometry = g;
  S.trailVerts = pos.length / 3;
  const c = d.color || [255, 255, 255];
  trailMat.color.setRGB(c[0] / 255, c[1] / 255, c[2] / 255, THREE.SRGBColorSpace);
}

function updateHitBoxes() {
  const t = S.t;
  const open = !!(S.row && (S.row.attacks || []).some((a) => a.start_time != null && t >= a.start_time - 1e-9
    && t <= a.end_time + 1e-9 && (a.bones || []).includes('weapon')));
  const parts = ui.hitboxes.checked && open ? weaponParts('weapon_part').filter((o) => o.userData.hit_box) : [];
  while (hitHelpers.length > parts.length) { const h = hitHelpers.pop(); scene.remove(h); h.geometry.dispose(); }
  parts.forEach((o, i) => {
    if (!hitHelpers[i]) { hitHelpers[i] = new THREE.BoxHelper(o, 0xff5050); scene.add(hitHelpers[i]); }
    hitHelpers[i].setFromObject(o.children.length || o.isMesh ? o : o);
  });
  S.hitBoxes = parts.length;
}

async function switchLod(lod) {
  if (!S.table) return;
  const keep = { id: S.row && S.row.id, t: S.t, playing: S.playing };
  S.lod = lod;
  await loadModel(`/models/p${S.character}_${lod}.glb`);
  await setWeapon(S.weapon);
  S.blend = null;
  if (keep.id != null) { play(keep.id, { blend: 0 }); seek(keep.t); if (!keep.playing) pause(); }
}

function fillLods(lods) {
  ui.lod.innerHTML = '';
  for (const l of lods) { const o = document.createElement('option'); o.value = l; o.textContent = l; ui.lod.appendChild(o); }
  ui.lod.disabled = lods.length < 2;
}

// the pose list ------------------------------------------------------------------------------
function fillPoseList() {
  ui.poses.innerHTML = '';
  for (const r of S.table.poses) {
    const el = document.createElement('div');
    el.className = 'pose' + (playable(r) ? '' : ' off');
    el.dataset.id = String(r.id);
    el.setAttribute('role', 'option');
    const loop = r.loop ? `loop ${r.loop.start_time.toFixed(2)}-${r.loop.end_time.toFixed(2)} s` : 'no loop';
    const why = playable(r) ? 'playable' : `<span class="why">not playable: ${esc(r.why || '')}</span>`;
    el.innerHTML = `<b>${r.id}</b><span>${esc(r.name || '')}</span><span>${r.duration != null ? r.duration.toFixed(2) + ' s' : '-'}</span>`
      + `<span class="meta">${loop} &middot; ${why}</span>`;
    el.title = playable(r) ? `play pose ${r.id}` : `pose ${r.id} cannot play: ${r.why}`;
    el.dataset.search = `${r.id} ${r.name || ''}`.toLowerCase();
    ui.poses.appendChild(el);
  }
  filterPoses();
  redrawNamesWhenTheirFontIsIn(S.table);
}
// Chinese names fall back to the shipped 'Meteor CJK' pieces (vendor/fonts), fetched as the
// names need them; Chromium may keep the boxes it drew for a name before its piece arrived,
// so each time a batch of pieces is in (and once all are) the names are set again (the same
// text, shaped anew).
function redrawNames() {
  for (const el of ui.poses.querySelectorAll('.pose > span:first-of-type')) {
    const t = el.textContent; el.textContent = ''; el.textContent = t;
  }
}
let namesWatched = false;
function redrawNamesWhenTheirFontIsIn(table) {
  const text = table.poses.map((r) => r.name || '').join('');
  if (!document.fonts || !/[\u2e80-\uffef]/.test(text)) return;
  if (!namesWatched) {
    namesWatched = true;
    document.fonts.addEventListener('loadingdone', () => requestAnimationFrame(redrawNames));
  }
  document.fonts.load("13px 'Meteor CJK'", text)
    .then(() => document.fonts.ready)
    .then(() => { if (S.table === table) requestAnimationFrame(redrawNames); })
    .catch(() => {});
}
function esc(s) { return String(s).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' })[c]); }
function filterPoses() {
  const q = ui.search.value.trim().toLowerCase();
  const only = ui.playableOnly.checked;
  let shown = 0, total = 0;
  for (const el of ui.poses.children) {
    el.hidden = (q !== '' && !el.dataset.search.includes(q)) || (only && el.classList.contains('off'));
    total += 1; shown += el.hidden ? 0 : 1;
  }
  const play = S.table ? S.table.poses.filter(playable).length : 0;
  ui.poseCount.textContent = `${shown} shown · ${play} of ${total} playable`;
}
function markCurrent() {
  for (const el of ui.poses.querySelectorAll('.current')) el.classList.remove('current');
  const el = S.row && ui.poses.querySelector(`[data-id="${S.row.id}"]`);
  if (el) el.classList.add('current');
}

// overlays -----------------------------------------------------------------------------------
function buildOverlays() {
  S.markers = [];
  S.skeletonHelper = new THREE.SkeletonHelper(S.model);
  S.skeletonHelper.material.depthTest = false;
  S.skeletonHelper.renderOrder = 10;
  scene.add(S.skeletonHelper);
  const box = meshBox(false);
  const r = Math.max(box.getSize(new THREE.Vector3()).y, 0.1) * 0.012;
  const boneGeo = new THREE.SphereGeometry(r, 8, 6);
  const dummyGeo = new THREE.OctahedronGeometry(r * 2);
  const boneMat = new THREE.MeshBasicMaterial({ color: 0x66ccff, depthTest: false });
  const dummyMat = new THREE.MeshBasicMaterial({ color: 0xffcc44, depthTest: false });
  S.model.traverse((o) => {
    const kind = o.userData && o.userData.kind;
    if (kind !== 'bone' && kind !== 'dummy') return;
    const m = new THREE.Mesh(kind === 'dummy' ? dummyGeo : boneGeo, kind === 'dummy' ? dummyMat : boneMat);
    m.renderOrder = 11;
    m.userData.label = `${o.name} (${kind})`;
    o.add(m);
    S.markers.push(m);
  });
  applySkeleton();
}
function applySkeleton() {
  const on = ui.skeleton.checked;
  if (S.skeletonHelper) S.skeletonHelper.visible = on;
  for (const m of S.markers) m.visible = on;
  if (!on) ui.tip.style.display = 'none';
}
function applyWireframe() {
  if (!S.model) return;
  S.model.traverse((o) => { if (o.isMesh && !S.markers.includes(o)) for (const m of [].concat(o.material)) m.wireframe = ui.wireframe.checked; });
}
const ray = new THREE.Raycaster();
function hover(ev) {
  if (!ui.skeleton.checked || !S.markers.length) return;
  const rect = renderer.domElement.getBoundingClientRect();
  const p = new THREE.Vector2(((ev.clientX - rect.left) / rect.width) * 2 - 1, -((ev.clientY - rect.top) / rect.height) * 2 + 1);
  ray.setFromCamera(p, camera);
  const hit = ray.intersectObjects(S.markers, false)[0];
  if (!hit) { ui.tip.style.display = 'none'; return; }
  ui.tip.textContent = hit.object.userData.label;
  ui.tip.style.left = `${ev.clientX - ui.stage.getBoundingClientRect().left + 12}px`;
  ui.tip.style.top = `${ev.clientY - ui.stage.getBoundingClientRect().top + 12}px`;
  ui.tip.style.display = 'block';
}

// bounds of the character's meshes only (not the overlay markers); precise = skinned vertices
function meshBox(precise) {
  const box = new THREE.Box3();
  S.model.traverse((o) => { if (o.isMesh && !S.markers.includes(o)) box.expandByObject(o, precise); });
  return box;
}

// stills: the on-screen view, or a front orthographic view framed like the CPU preview
function snapshot(opts = {}) {
  const size = Math.max(16, Math.min(4096, Number(opts.size) || 512));
  state(); pose();
  let cam = camera;
  const hidden = [];
  const hide = (o) => { if (o && o.visible) { o.visible = false; hidden.push(o); } };
  if (opts.view === 'front') {
    S.model.updateMatrixWorld(true);
    const box = meshBox(true);
    const margin = opts.margin ?? 0.06;
    const span = Math.max(box.max.x - box.min.x, box.max.y - box.min.y) * (1 + 2 * margin) || 1;
    const c = box.getCenter(new THREE.Vector3());
    cam = new THREE.OrthographicCamera(-span / 2, span / 2, span / 2, -span / 2, 0.001, 1000);
    cam.position.set(c.x, c.y, box.max.z + 10);
    cam.lookAt(c.x, c.y, box.max.z);
    hide(grid); hide(ground); hide(S.skeletonHelper); S.markers.forEach(hide);
  }
  const target = new THREE.WebGLRenderTarget(size, size, { samples: 4, colorSpace: THREE.SRGBColorSpace });
  const bg = scene.background;
  if (opts.view === 'front') scene.background = new THREE.Color().setRGB(40 / 255, 44 / 255, 52 / 255, THREE.SRGBColorSpace);
  const aspect = camera.aspect;
  if (cam === camera) { camera.aspect = 1; camera.updateProjectionMatrix(); }
  renderer.setRenderTarget(target);
  renderer.render(scene, cam);
  const px = new Uint8Array(size * size * 4);
  renderer.readRenderTargetPixels(target, 0, 0, size, size, px);
  renderer.setRenderTarget(null);
  target.dispose();
  scene.background = bg;
  if (cam === camera) { camera.aspect = aspect; camera.updateProjectionMatrix(); }
  hidden.forEach((o) => { o.visible = true; });
  const canvas = document.createElement('canvas');
  canvas.width = canvas.height = size;
  const ctx = canvas.getContext('2d');
  const img = ctx.createImageData(size, size);
  for (let y = 0; y < size; y++) img.data.set(px.subarray((size - 1 - y) * size * 4, (size - y) * size * 4), y * size * 4);
  ctx.putImageData(img, 0, 0);
  return canvas.toDataURL('image/png');
}

// overlays from scripts: {skeleton, wireframe, rootMotion, lod}; resolves when applied
async function overlay(opts = {}) {
  if (opts.skeleton != null) { ui.skeleton.checked = !!opts.skeleton; applySkeleton(); }
  if (opts.wireframe != null) { ui.wireframe.checked = !!opts.wireframe; applyWireframe(); }
  if (opts.rootMotion != null) { ui.rootmotion.checked = !!opts.rootMotion; S.offset.set(0, 0, 0); }
  if (opts.trail != null) { ui.trail.checked = !!opts.trail; if (!opts.trail) clearTrail(); }
  if (opts.hitBoxes != null) ui.hitboxes.checked = !!opts.hitBoxes;
  if (opts.lod != null && opts.lod !== S.lod) {
    if (![...ui.lod.options].some((o) => o.value === opts.lod)) throw new Error(`no LOD ${opts.lod} for p${S.character}`);
    ui.lod.value = opts.lod;
    await switchLod(opts.lod);
  }
  let triangles = 0;
  S.model.traverse((o) => { if (o.isMesh && !S.markers.includes(o)) triangles += (o.geometry.index ? o.geometry.index.count : o.geometry.attributes.position.count) / 3; });
  pose();
  return { skeleton: ui.skeleton.checked, wireframe: ui.wireframe.checked, rootMotion: ui.rootmotion.checked,
    lod: S.lod, triangles, position: holder.position.toArray(), height: S.height,
    trail: ui.trail.checked, trailVertices: S.trailVerts || 0, hitBoxes: S.hitBoxes || 0 };
}

// where each bone / dummy marker is on the canvas (CSS pixels), for scripts and tests
function markers() {
  pose(); S.model.updateMatrixWorld(true);
  const rect = renderer.domElement.getBoundingClientRect();
  return S.markers.map((m) => {
    const v = m.getWorldPosition(new THREE.Vector3()).project(camera);
    return { label: m.userData.label, x: rect.left + ((v.x + 1) / 2) * rect.width, y: rect.top + ((1 - v.y) / 2) * rect.height };
  });
}

function screenshot() {
  renderer.render(scene, camera);
  renderer.domElement.toBlob((blob) => {
    if (!blob) return;
    const a = document.createElement('a');
    a.href = URL.createObjectURL(blob);
    a.download = `p${S.character}_pose${S.row ? S.row.id : 'rest'}_${S.t.toFixed(3)}s.png`;
    a.click();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
  }, 'image/png');
}

// wiring -------------------------------------------------------------------------------------
function wire() {
  ui.character.addEventListener('change', () => select(ui.character.value)
    .then(() => (editor ? editor.onCharacter() : null)).catch(report));
  ui.search.addEventListener('input', filterPoses);
  ui.playableOnly.addEventListener('change', filterPoses);
  ui.poses.addEventListener('click', (ev) => {
    const el = ev.target.closest('.pose');
    if (el && !el.classList.contains('off')) {
      try { play(Number(el.dataset.id)); if (editor) editor.onPick(Number(el.dataset.id)); } catch (e) { report(e); }
    } else if (el && editor) editor.onPick(Number(el.dataset.id));   // a pose that cannot play can still be edited
  });
  ui.play.addEventListener('click', () => (S.playing ? pause() : resume()));
  ui.back.addEventListener('click', () => stepFrame(-1));
  ui.fwd.addEventListener('click', () => stepFrame(1));
  ui.speed.addEventListener('change', () => setSpeed(ui.speed.value));
  ui.scrub.addEventListener('input', () => { pause(); seek(Number(ui.scrub.value)); });
  ui.skeleton.addEventListener('change', applySkeleton);
  ui.wireframe.addEventListener('change', applyWireframe);
  ui.rootmotion.addEventListener('change', () => { S.offset.set(0, 0, 0); frameCamera(); });
  ui.lod.addEventListener('change', () => switchLod(ui.lod.value).catch(report));
  ui.weapon.addEventListener('change', () => setWeapon(ui.weapon.value || null).catch(report));
  ui.shot.addEventListener('click', screenshot);
  renderer.domElement.addEventListener('pointermove', hover);
  window.addEventListener('keydown', (ev) => {
    if (ev.target && ['INPUT', 'SELECT'].includes(ev.target.tagName)) return;
    if (ev.key === ' ') { ev.preventDefault(); if (S.playing) pause(); else resume(); }
    if (ev.key === ',') stepFrame(-1);
    if (ev.key === '.') stepFrame(1);
  });
}

function report(e) {
  console.warn(e);
  setStatus(String(e && e.message ? e.message : e), true);
}

function frame() {
  if (S.rig && S.row) {
    advance(performance.now());
    pose();
    updateTrail();
    updateHitBoxes();
    ui.scrub.value = String(S.t);
    ui.clock.textContent = `${S.t.toFixed(3)} / ${S.row.duration.toFixed(3)} s` + (S.blend ? ` (${S.blend.mode} ${Math.round(100 * blendWeight())}%)` : '');
    timeline.update(S.t);
  }
  updateButtons();
  controls.update();
  renderer.render(scene, camera);
}

export async function start() {
  resize();
  S.listing = await getJSON('/api/characters.json');
  for (const c of S.listing.characters) {
    const o = document.createElement('option');
    o.value = String(c.number);
    // short: the file names only (a long label is cut by the picker); the phrases are in the title and the note below
    const files = c.missing.map((m) => m.split(' (')[0]);
    o.textContent = `p${c.number}` + (files.length ? ` (no ${files.join(', ')})` : '');
    o.title = c.missing.join('; ');
    ui.character.appendChild(o);
  }
  ui.rootmotion.checked = S.listing.options.root_motion !== 'drop';
  wire();
  window.meteorViewer = {
    characters: () => S.listing.characters.map((c) => c.number),
    select,
    poses: () => (S.table ? S.table.poses.map((r) => ({
      id: r.id, name: r.name, duration: r.duration,
      loop: r.loop ? [r.loop.start_time, r.loop.end_time] : null, playable: playable(r),
    })) : []),
    play: (p, opts) => play(p, opts || {}),
    pause, resume, seek, setSpeed, state,
    weapons: () => (S.table ? [...(S.table.weapons || [])] : []),
    setWeapon,
    objects: () => [...(S.listing.objects || [])],
    showObject,
    snapshot, screenshot, overlay, markers,
  };
  if (S.listing.edit) {
    editor = initEditor({
      S, ui, listing: S.listing, timeline, play: (id, o) => play(id, o || {}), seek, pause, state, setStatus, report,
      addClip: async (buffer, poseId) => {   // an edited pose's animation (a GLB of the skeleton alone)
        const gltf = await new GLTFLoader().parseAsync(buffer, '');
        const clip = gltf.animations[0];
        S.editedClips.set(poseId, clip);
        return S.rig.addClip(S.model, clip);
      },
    });
    window.meteorViewer.edit = editor.api;
  }
  renderer.setAnimationLoop(frame);
  if (S.listing.object) { await showObject(S.listing.object.object); return; }
  await select(S.listing.default);
  if (editor) await editor.onCharacter();
}
