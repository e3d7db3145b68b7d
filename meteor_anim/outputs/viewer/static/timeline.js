// meteor-anim viewer timeline: the tracks of one pose (speed segments, Blend windows,
// attack windows with their bones, the NextPose input window, drag, loop range) under a scrub
// bar.  All times come in seconds from the server's pose table (the game's clock).

const fmt = (x) => (x == null ? '-' : Number(x).toFixed(3));

function span(track, cls, a, b, duration, text, title) {
  if (a == null || b == null || !(duration > 0)) return;
  const el = document.createElement('div');
  el.className = `span ${cls}`;
  el.style.left = `${(100 * Math.max(0, a)) / duration}%`;
  el.style.width = `${Math.max(0.4, (100 * (Math.min(b, duration) - Math.max(0, a))) / duration)}%`;
  el.textContent = text;
  el.title = title;
  track.appendChild(el);
  return el;
}

// in the editor a span names the block it draws (list + index) and can be dragged
function editable(el, list, index, field0, field1) {
  if (!el || !list) return;
  el.classList.add('edit');
  Object.assign(el.dataset, { list, index: String(index), f0: field0, f1: field1 });
}

export class Timeline {
  constructor(root) {
    this.root = root;
    this.playhead = root.querySelector('#playhead');
    this.duration = 0;
  }

  // edit: draw every block of the pose (not only the windows in force) as draggable spans
  show(row, edit = false) {
    for (const el of [...this.root.querySelectorAll('.track')]) el.remove();
    this.duration = row ? row.duration || 0 : 0;
    this.row = row;
    if (!row) return;
    const d = this.duration;
    const add = (label) => {
      const t = document.createElement('div');
      t.className = 'track';
      t.dataset.track = label;
      const l = document.createElement('span');
      l.className = 'label';
      l.textContent = label;
      t.appendChild(l);
      this.root.insertBefore(t, this.playhead);
      return t;
    };
    const w = row.windows || {};
    const seg = add('speed');
    (row.segments || []).forEach((sg, i) => {
      editable(span(seg, sg.kind === 'blend' ? 'blend' : 'seg', sg.start_time, sg.end_time, d, `x${sg.speed || 1}`,
        `${sg.kind} segment, frames ${sg.start}-${sg.end}, speed ${sg.speed}: ${fmt(sg.start_time)}-${fmt(sg.end_time)} s`),
      edit ? 'segments' : null, i, 'start', 'end');
    });
    // the windows as the game applies them (model.timing.PoseTiming.windows, from the server)
    const blend = add('blend');
    for (const [a, b] of w.blend || []) {
      span(blend, 'blend', a, b, d, 'cut in', `a queued move cuts in at once: ${fmt(a)}-${fmt(b)} s (Blend segment)`);
    }
    const att = add('attacks');
    if (edit) {
      (row.attacks || []).forEach((a, i) => editable(span(att, 'attack', a.start_time, a.end_time, d, (a.bones || []).join(' '),
        `attack ${i}: frames ${a.start}-${a.end}, bones: ${(a.bones || []).join(', ')}`), 'attacks', i, 'start', 'end'));
    } else {
      for (const [a, b, bones] of w.attack || []) {
        span(att, 'attack', a, b, d, (bones || []).join(' '), `attack ${fmt(a)}-${fmt(b)} s, bones: ${(bones || []).join(', ')}`);
      }
    }
    const nx = add('next pose');
    const nps = row.next_poses || [];
    const last = nps.slice(-1)[0];                          // only the last NextPose block counts
    if (edit && last) {
      editable(span(nx, 'next', last.start_time, last.end_time, d, `input; blend ${last.time} s`,
        `NextPose: frames ${last.start}-${last.end}, blend time ${last.time} s`), 'next_poses', nps.length - 1, 'start', 'end');
    } else if (w.next_pose) {
      span(nx, 'next', w.next_pose[0], w.next_pose[1], d, `input; blend ${last ? last.time : '-'} s`,
        `NextPose: the next move is accepted ${fmt(w.next_pose[0])}-${fmt(w.next_pose[1])} s`
        + (last ? ` (frames ${last.start}-${last.end}, blend time ${last.time} s)` : ''));
    }
    const dr = add('drag');
    const drags = row.drags || [];
    if (edit && drags.length) {
      const k = drags.length - 1;
      editable(span(dr, 'drag', drags[k].start_time, drags[k].end_time, d, 'trail',
        `weapon trail (Drag): frames ${drags[k].start}-${drags[k].end}`), 'drags', k, 'start', 'end');
    } else if (w.drag) span(dr, 'drag', w.drag[0], w.drag[1], d, 'trail', `weapon trail (Drag) ${fmt(w.drag[0])}-${fmt(w.drag[1])} s`);
    const lp = add('loop');
    if (row.loop) {
      editable(span(lp, 'loop', row.loop.start_time, row.loop.end_time, d, 'loop',
        `game loop, frames ${row.loop.start_frame}-${row.loop.end_frame} (${fmt(row.loop.start_time)}-${fmt(row.loop.end_time)} s)`),
      edit ? 'pose' : null, 0, 'loop_start', 'loop_end');
    }
  }

  update(time) {
    const d = this.duration;
    const frac = d > 0 ? Math.min(Math.max(time / d, 0), 1) : 0;
    const track = this.root.querySelector('.track');
    const w = track ? track.clientWidth : 0;
    this.playhead.style.left = `${frac * w}px`;
  }
}
