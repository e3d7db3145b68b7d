// meteor-anim viewer boot: load each module the page needs on its own, so that when one
// cannot be loaded the page says which, in words, instead of staying at "loading...".
const status = document.getElementById('status');

function fail(lines) {
  status.classList.add('error');
  status.textContent = 'The viewer could not start:\n' + lines.join('\n');
  window.meteorViewerError = lines.join('\n');
}

const modules = [
  ['three', 'three.js'],
  ['three/addons/loaders/GLTFLoader.js', 'three.js GLTFLoader'],
  ['three/addons/controls/OrbitControls.js', 'three.js OrbitControls'],
];
const failed = [];
for (const [spec, label] of modules) {
  try {
    await import(spec);
  } catch (e) {
    failed.push(`- ${label} (${spec}) failed to load: ${e && e.message ? e.message : e}`);
  }
}
if (failed.length) {
  fail(failed);
} else {
  try {
    const viewer = await import('/viewer.js');
    await viewer.start();
  } catch (e) {
    fail([`- the viewer script failed: ${e && e.message ? e.message : e}`]);
    console.warn(e);
  }
}
