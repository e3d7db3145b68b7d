// meteor-anim viewer: the pose-table editor (meteor-anim view --edit).  Every change goes to
// the server, which checks it with the library's rules (meteor_anim.formats.pos.edit) and
// answers the pose on its new clock; the page only shows and previews.  Contract for scripts
// and tests: window.meteorViewer.edit (docs/viewer.md).
const LISTS = {
  segments: { label: 'segments (Blend / Action)', fields: ['kind', 'start', 'end', 'speed'] },
  attacks: { label: 'Attack windows', fields: ['start', 'end', 'bones'] },
  next_poses: { label: 'NextPose (input window, blend time)', fields: ['start', 'end', 'time'] },
  drags: { label: 'Drag (weapon trail)', fields: ['start', 'end', 'time'] },
};
const SCALARS = ['start', 'end', 'loop_start', 'loop_end', 'link', 'name'];

export function initEditor(ctx) {
  const { S, ui } = ctx;
  const token = ctx.listing.edit.token;
  const panel = document.getElementById('editor');
  panel.hidden = false;
  const E = { current: null, pose: null, state: null, chain: null, clocks: new Map(), bones: [], last: performance.now() };
  S.editing = true;

  const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' })[c]);

  async function call(verb, body) {
    let r;
    try {
      r = await fetch(`/api/edit/p${S.character}/${verb}`, {
        method: 'POST', headers: { 'Content-Type': 'application/json', 'X-Meteor-Token': token },
        body: JSON.stringify(body || {}),
      });
    } catch (e) { return { error: `the viewer's server did not answer (${e.message})`, field: '' }; }
    const text = await r.text();
    let data;
    try { data = JSON.parse(text); } catch (e) { data = { error: text.trim() || `HTTP ${r.status}`, field: '' }; }
    if (!r.ok && !data.error) data = { error: `HTTP ${r.status}`, field: '' };
    if (data.state) setState(data.state);
    return data;
  }

  function setState(st) {
    E.state = st;
    const el = document.getElementById('edit-dirty');
    el.textContent = st.dirty ? `unsaved: pose ${st.unsaved.join(', ')}` : 'no unsaved changes';
    el.classList.toggle('dirty', !!st.dirty);
    document.getElementById('edit-undo').disabled = !st.undo;
    document.getElementById('edit-redo').disabled = !st.redo;
  }

  // the answer to an edit: the new row (played at once), the pose's table (the form)
  async function applyAnswer(data, force = false) {
    const row = data.row, pose = data.pose;
    const old = S.rows.get(row.id) || {};
    const merged = { ...row, animation: old.animation, shown: old.shown, why: old.why };
    const clock = JSON.stringify([pose.start, pose.end, pose.key_times]);
    const before = E.clocks.get(row.id);
    E.clocks.set(row.id, clock);
    if ((force || (before !== undefined && before !== clock)) && merged.shown) {
      const r = await fetch(`/api/edit/p${S.character}/pose/${row.id}.glb?r=${data.state.revision}`);
      if (!r.ok) throw new Error(`pose ${row.id}: ${r.status} ${(await r.text()).trim()}`);
      merged.animation = await ctx.addClip(await r.arrayBuffer(), row.id);
    }
    S.rows.set(row.id, merged);
    const i = S.table.poses.findIndex((p) => p.id === row.id);
    if (i >= 0) S.table.poses[i] = merged;
    if (S.row && S.row.id === row.id) {
      const t = S.t, playing = S.playing;
      ctx.play(row.id, { blend: 0 });
      ctx.seek(Math.min(t, merged.duration || 0));
      if (!playing) ctx.pause();
    }
    if (E.current === row.id) { E.pose = pose; render(); }
  }

  // the form ------------------------------------------------------------------------------
  function input(field, value, kind = 'number', extra = '') {
    const v = value == null ? '' : (Array.isArray(value) ? value.join(', ') : value);
    if (kind === 'kind') {
      return `<select data-field="${field}">${['blend', 'action'].map((k) => `<option${k === v ? ' selected' : ''}>${k}</option>`).join('')}</select>`;
    }
    const type = kind === 'text' ? 'text' : 'number';
    const step = kind === 'float' ? ' step="0.01"' : ' step="1"';
    return `<input data-field="${field}" type="${type}"${type === 'number' ? step : ''} value="${esc(v)}" ${extra}>`;
  }
  function fieldKind(list, f) {
    if (f === 'kind') return 'kind';
    if (f === 'bones' || f === 'name') return 'text';
    if (f === 'speed' || f === 'time') return 'float';
    return 'int';
  }

  function render() {
    const body = document.getElementById('edit-form');
    const p = E.pose;
    if (!p) { body.innerHTML = ''; return; }
    const t = p.table;
    document.getElementById('edit-title').textContent = `pose ${p.id} ${p.name || ''}` + (p.playable === false ? ' (cannot play here)' : '');
    let html = '<div class="edit-row">';
    for (const f of SCALARS) {
      html += `<label>${f} ${input(f, t[f], fieldKind(null, f), f === 'name' ? 'size="10"' : '')}</label><span class="err" data-for="${f}"></span>`;
    }
    html += '</div>';
    for (const [list, spec] of Object.entries(LISTS)) {
      html += `<div class="edit-list"><b>${spec.label}</b> <button type="button" data-add="${list}">+ add</button><span class="err" data-for="${list}"></span>`;
      (t[list] || []).forEach((blk, i) => {
        html += `<div class="edit-row" data-list="${list}" data-index="${i}"><span class="idx">${i}</span>`;
        for (const f of spec.fields) {
          const fld = `${list}[${i}].${f}`;
          html += `<label>${f} ${input(fld, blk[f], fieldKind(list, f), f === 'bones' ? 'list="edit-bones" size="18"' : '')}</label><span class="err" data-for="${fld}"></span>`;
        }
        html += `<button type="button" data-remove="${list}" data-index="${i}" title="remove">&times;</button></div>`;
      });
      html += '</div>';
    }
    body.innerHTML = html;
    const dl = document.getElementById('edit-bones');
    dl.innerHTML = E.bones.map((b) => `<option value="${esc(b)}">`).join('');
    const nx = document.getElementById('edit-next');
    if (!nx.dataset.touched) nx.value = t.link != null && t.link !== 0 ? String(t.link) : String(p.id + 1);
  }

  function clearErrors() {
    for (const el of panel.querySelectorAll('.err')) el.textContent = '';
    for (const el of panel.querySelectorAll('.bad')) el.classList.remove('bad');
    document.getElementById('edit-error').textContent = '';
  }
  function showError(data) {
    const f = data.field || '';
    let spot = f && panel.querySelector(`.err[data-for="${CSS.escape(f)}"]`);
    if (!spot && f) {
      const base = f.replace(/\[\d+\]$/, '').replace(/\.\w+\[\d+\]$/, '');
      spot = panel.querySelector(`.err[data-for="${CSS.escape(base)}"]`) || panel.querySelector(`.err[data-for="${CSS.escape(f.split('[')[0])}"]`);
    }
    const inp = f && panel.querySelector(`[data-field="${CSS.escape(f)}"]`);
    if (inp) inp.classList.add('bad');
    (spot || document.getElementById('edit-error')).textContent = data.error;
    ctx.setStatus(`not changed: ${data.error}`, true);
  }

  function readValue(el, f) {
    const kind = fieldKind(null, f);
    const raw = el.value.trim();
    if (kind === 'kind' || kind === 'text') {
      if (f === 'bones') return raw ? raw.split(/[,\s]+/).filter(Boolean) : [];
      return raw === '' ? null : raw;
    }
    if (raw === '') return null;
    const n = Number(raw);
    return Number.isFinite(n) ? n : raw;
  }

  function patchFor(field, value) {
    const m = /^(\w+)\[(\d+)\]\.(\w+)$/.exec(field);
    if (!m) return { [field]: value };
    const [, list, i, f] = m;
    const blocks = (E.pose.table[list] || []).map((b) => ({ ...b }));
    blocks[Number(i)][f] = value;
    return { [list]: blocks };
  }

  // the API -------------------------------------------------------------------------------
  async function open(id) {
    const data = await call('pose', { pose: Number(id) });
    if (data.error) return data;
    E.current = data.pose.id;
    E.pose = data.pose;
    E.clocks.set(data.pose.id, JSON.stringify([data.pose.start, data.pose.end, data.pose.key_times]));
    render();
    if (S.row && S.row.id === E.current) ctx.timeline.show(S.row, true);
    return data.pose;
  }

  async function set(id, patch) {
    clearErrors();
    if (E.current !== Number(id)) await open(id);
    const data = await call('set', { pose: Number(id), patch });
    if (data.error) { render(); showError(data); return data; }
    await applyAnswer(data);
    for (const w of data.result.warnings) ctx.setStatus(`note: ${w}`);
    if (!data.result.warnings.length) ctx.setStatus(`pose ${id}: ${data.result.changed.join(', ') || 'nothing changed'} (unsaved)`);
    return data.result;
  }

  async function undoRedo(verb) {
    clearErrors();
    const data = await call(verb, {});
    if (data.error) { showError(data); return data; }
    if (E.current !== data.pose.id) { E.current = data.pose.id; }
    await applyAnswer(data);
    ctx.setStatus(`${verb}: pose ${data.pose.id}`);
    return data.pose;
  }

  async function save() {
    clearErrors();
    const data = await call('save', {});
    if (data.error) { showError(data); return data; }
    ctx.setStatus(data.written ? `saved ${data.poses_changed.length} pose(s) to ${data.written}` + (data.backup ? `; backup ${data.backup}` : '')
      : 'nothing to save');
    return { written: data.written, poses_changed: data.poses_changed, backup: data.backup };
  }

  async function chain(id, next, opts = {}) {
    const data = await call('chain', { pose: Number(id), next: Number(next), ...(opts.at != null ? { at: opts.at } : {}) });
    if (data.error) { showError(data); return data; }
    const starts = data.events.filter((e) => e.type === 'pose_started' && e.t > 1e-9);
    ctx.play(Number(id), { blend: 0 });
    E.chain = { starts, elapsed: 0, k: 0, end: data.ticks.length ? data.ticks[data.ticks.length - 1].t : 0 };
    E.last = performance.now();
    ctx.setStatus(`chain: pose ${id}, then ${next} queued at ${data.at.toFixed(3)} s: `
      + (data.queued ? starts.map((e) => `${e.pose} at ${e.t.toFixed(3)} s (blend ${Number(e.blend || 0).toFixed(2)} s)`).join(', ') || 'no next pose started'
        : 'refused by the playing pose'));
    return data;
  }

  // the chain preview follows the action player's schedule on the page's clock
  function tick(now) {
    const dt = ((now - E.last) / 1000) * (S.playing ? S.speed : 0);
    E.last = now;
    const c = E.chain;
    if (c) {
      c.elapsed += dt;
      while (c.k < c.starts.length && c.starts[c.k].t <= c.elapsed + 1e-9) {
        const e = c.starts[c.k++];
        try { ctx.play(e.pose, { blend: Number(e.blend || 0) }); } catch (err) { ctx.report(err); E.chain = null; break; }
      }
      if (E.chain && c.elapsed >= c.end) E.chain = null;
    }
    requestAnimationFrame(tick);
  }
  requestAnimationFrame(tick);

  // wiring --------------------------------------------------------------------------------
  panel.addEventListener('change', (ev) => {
    const el = ev.target.closest('[data-field]');
    if (!el || !E.pose) return;
    const field = el.dataset.field;
    const f = field.split('.').pop();
    set(E.pose.id, patchFor(field, readValue(el, f))).catch(ctx.report);
  });
  panel.addEventListener('click', (ev) => {
    const add = ev.target.closest('[data-add]'), rem = ev.target.closest('[data-remove]');
    if (!E.pose || !(add || rem)) return;
    const t = E.pose.table;
    if (add) {
      const list = add.dataset.add;
      const mid = Math.round((t.start + t.end) / 2);
      const fresh = { segments: { kind: 'blend', start: t.start, end: mid, speed: 1 },
        attacks: { start: mid, end: Math.min(mid + 3, t.end), bones: ['weapon'] },
        next_poses: { start: mid, end: t.end, time: 0.1 }, drags: { start: mid, end: Math.min(mid + 3, t.end), time: 0.05 } }[list];
      set(E.pose.id, { [list]: [...(t[list] || []), fresh] }).catch(ctx.report);
    } else {
      const list = rem.dataset.remove, i = Number(rem.dataset.index);
      set(E.pose.id, { [list]: (t[list] || []).filter((_, k) => k !== i) }).catch(ctx.report);
    }
  });
  document.getElementById('edit-undo').addEventListener('click', () => undoRedo('undo').catch(ctx.report));
  document.getElementById('edit-redo').addEventListener('click', () => undoRedo('redo').catch(ctx.report));
  document.getElementById('edit-save').addEventListener('click', () => save().catch(ctx.report));
  const nx = document.getElementById('edit-next');
  nx.addEventListener('input', () => { nx.dataset.touched = '1'; });
  document.getElementById('edit-chain').addEventListener('click', () => {
    if (E.pose) chain(E.pose.id, Number(nx.value)).catch(ctx.report);
  });
  window.addEventListener('keydown', (ev) => {
    if (ev.target && ['INPUT', 'SELECT', 'TEXTAREA'].includes(ev.target.tagName)) return;
    const mod = ev.ctrlKey || ev.metaKey;
    if (!mod) return;
    const k = ev.key.toLowerCase();
    if (k === 'z' && !ev.shiftKey) { ev.preventDefault(); undoRedo('undo').catch(ctx.report); }
    else if ((k === 'z' && ev.shiftKey) || k === 'y') { ev.preventDefault(); undoRedo('redo').catch(ctx.report); }
    else if (k === 's') { ev.preventDefault(); save().catch(ctx.report); }
  });
  window.addEventListener('beforeunload', (ev) => {
    if (E.state && E.state.dirty) { ev.preventDefault(); ev.returnValue = ''; }
  });

  // dragging spans on the timeline: the edges move start or end, the middle moves both
  const tracks = document.getElementById('tracks');
  let drag = null;
  tracks.addEventListener('pointerdown', (ev) => {
    const el = ev.target.closest('.span.edit');
    if (!el || !E.pose || !S.row || S.row.id !== E.pose.id) return;
    const r = el.getBoundingClientRect();
    const edge = ev.clientX - r.left < 6 ? 'start' : (r.right - ev.clientX < 6 ? 'end' : 'move');
    drag = { el, edge, x0: ev.clientX, left: el.offsetLeft, width: el.offsetWidth, track: el.parentElement.clientWidth };
    el.setPointerCapture(ev.pointerId);
    ev.preventDefault();
  });
  tracks.addEventListener('pointermove', (ev) => {
    if (!drag) return;
    const dx = ev.clientX - drag.x0;
    if (drag.edge === 'start') { drag.el.style.left = `${drag.left + dx}px`; drag.el.style.width = `${Math.max(2, drag.width - dx)}px`; }
    else if (drag.edge === 'end') drag.el.style.width = `${Math.max(2, drag.width + dx)}px`;
    else drag.el.style.left = `${drag.left + dx}px`;
  });
  tracks.addEventListener('pointerup', (ev) => {
    if (!drag) return;
    const d = drag; drag = null;
    const dx = ev.clientX - d.x0;
    if (Math.abs(dx) < 2) return;
    const secs = (dx / d.track) * (S.row.duration || 0);
    dropSpan(d.el.dataset, d.edge, secs).catch(ctx.report);
  });

  function frameAt(seconds) {
    const kt = E.pose.key_times || [];
    let best = 0;
    for (let i = 1; i < kt.length; i++) if (Math.abs(kt[i] - seconds) < Math.abs(kt[best] - seconds)) best = i;
    return E.pose.table.start + best;
  }
  function timeOf(frame) {
    const kt = E.pose.key_times || [];
    const k = Math.min(Math.max(frame - E.pose.table.start, 0), kt.length - 1);
    return kt[k] || 0;
  }
  async function dropSpan(ds, edge, secs) {
    const t = E.pose.table;
    const list = ds.list, i = Number(ds.index), f0 = ds.f0, f1 = ds.f1;
    const blk = list === 'pose' ? t : t[list][i];
    const a = blk[f0], b = blk[f1];
    let na = a, nb = b;
    if (edge === 'start' || edge === 'move') na = frameAt(timeOf(a) + secs);
    if (edge === 'end') nb = frameAt(timeOf(b) + secs);
    if (edge === 'move') nb = b + (na - a);
    if (na === a && nb === b) { ctx.timeline.show(S.row, true); return; }
    const patch = list === 'pose' ? { [f0]: na, [f1]: nb } : { [list]: t[list].map((x, k) => (k === i ? { ...x, [f0]: na, [f1]: nb } : x)) };
    const r = await set(E.pose.id, patch);
    if (r && r.error) ctx.timeline.show(S.row, true);
  }

  return {
    api: {
      pose: async (id) => { const d = await call('pose', { pose: Number(id) }); return d.error ? d : d.pose; },
      open, set, undo: () => undoRedo('undo'), redo: () => undoRedo('redo'), save, chain,
      state: () => ({ ...(E.state || {}), current: E.current, chaining: !!E.chain }),
    },
    // a character was (re)loaded from the files: show its unsaved edits again, open its pose
    onCharacter: async () => {
      Object.assign(E, { current: null, pose: null, chain: null });
      E.clocks.clear();
      E.bones = [...(S.table.nodes || []).map((n) => n.name), 'weapon', 'weaponL', 'effect'];
      const st = await call('state', {});
      for (const id of (st.state && st.state.unsaved) || []) {
        const d = await call('pose', { pose: id });
        if (!d.error) await applyAnswer(d, true);
      }
      if (S.row) await open(S.row.id);
    },
    // the page played another pose from its list: the form follows
    onPick: (id) => { if (!E.chain) open(id).catch(ctx.report); },
    setBones: (names) => { E.bones = names; },
    dirty: () => !!(E.state && E.state.dirty),
  };
}
