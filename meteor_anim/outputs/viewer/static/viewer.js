// meteor-anim viewer: loads /poses.json and the GLB it names, plays the chosen pose.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const status = document.getElementById('status');
const select = document.getElementById('pose');
const loopBox = document.getElementById('loop');

const renderer = new THREE.WebGLRenderer({ antialias: true });
renderer.setPixelRatio(window.devicePixelRatio);
renderer.setSize(window.innerWidth, window.innerHeight);
document.body.appendChild(renderer.domElement);

const scene = new THREE.Scene();
scene.background = new THREE.Color(0x202428);
scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 2.0));
const sun = new THREE.DirectionalLight(0xffffff, 1.5);
sun.position.set(3, 5, 4);
scene.add(sun);
scene.add(new THREE.GridHelper(10, 20, 0x555555, 0x333333));

const camera = new THREE.PerspectiveCamera(45, window.innerWidth / window.innerHeight, 0.01, 1000);
camera.position.set(0, 1.2, 4);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(0, 0.9, 0);
controls.update();

const clock = new THREE.Clock();
let mixer = null;
let clips = [];
let action = null;

function play() {
  if (!mixer) return;
  const entry = JSON.parse(select.value || 'null');
  if (action) action.stop();
  if (!entry) return;
  const clip = clips[entry.animation];
  if (!clip) return;
  action = mixer.clipAction(clip);
  action.setLoop(loopBox.checked ? THREE.LoopRepeat : THREE.LoopOnce, Infinity);
  action.clampWhenFinished = true;
  action.reset().play();
  status.textContent = `${entry.name || 'pose ' + entry.id}: ${entry.duration.toFixed(2)} s`
    + (entry.loop ? `, game loop ${entry.loop[0].toFixed(2)}-${entry.loop[1].toFixed(2)} s` : '');
}

async function main() {
  const table = await (await fetch('/poses.json')).json();
  for (const p of table.poses) {
    const opt = document.createElement('option');
    opt.value = JSON.stringify(p);
    opt.textContent = `${p.id} ${p.name || ''} (${p.duration.toFixed(2)} s)`;
    select.appendChild(opt);
  }
  const gltf = await new GLTFLoader().loadAsync(table.glb);
  scene.add(gltf.scene);
  const box = new THREE.Box3().setFromObject(gltf.scene);
  const size = box.getSize(new THREE.Vector3()).length() || 2;
  const centre = box.getCenter(new THREE.Vector3());
  controls.target.copy(centre);
  camera.position.copy(centre).add(new THREE.Vector3(0, size * 0.2, size * 1.2));
  controls.update();
  mixer = new THREE.AnimationMixer(gltf.scene);
  clips = gltf.animations;
  status.textContent = `p${table.character}: ${clips.length} animations`;
  select.addEventListener('change', play);
  loopBox.addEventListener('change', play);
  if (table.poses.length) play();
}

window.addEventListener('resize', () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
});

renderer.setAnimationLoop(() => {
  if (mixer) mixer.update(clock.getDelta());
  renderer.render(scene, camera);
});

main().catch((e) => { status.textContent = 'error: ' + e; console.error(e); });
