// meteor-anim viewer timeline: the tracks of one pose (speed segments, Blend segments,
// attack windows with their bones, NextPose, drag, loop range) under a scrub bar.
// All times come in seconds from the server's pose table (the game's clock).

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
}

export class Timeline {
  constructor(root) {
    this.root = root;
    this.playhead = root.querySelector('#playhead');
    this.duration = 0;
  }

  show(row) {
    for (const el of [...this.root.querySelectorAll('.track')]) el.remove();
    this.duration = row ? row.duration || 0 : 0;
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
    const seg = add('speed');
    const blend = add('blend');
    for (const s of row.segments || []) {
      const tr = s.kind === 'blend' ? blend : seg;
      span(tr, s.kind === 'blend' ? 'blend' : 'seg', s.start_time, s.end_time, d, `x${s.speed ?? 1}`,
        `${s.kind} segment, frames ${s.start}-${s.end}, speed ${s.speed}: ${fmt(s.start_time)}-${fmt(s.end_time)} s`);
    }
    const att = add('attacks');
    for (const a of row.attacks || []) {
      span(att, 'attack', a.start_time, a.end_time, d, (a.bones || []).join(' '),
        `attack, frames ${a.start}-${a.end} (${fmt(a.start_time)}-${fmt(a.end_time)} s), bones: ${(a.bones || []).join(', ')}`);
    }
    const nx = add('next pose');
    const np = (row.next_poses || []).slice(-1);   // only the last NextPose block counts
    for (const n of np) {
      span(nx, 'next', n.start_time, n.end_time, d, `blend ${n.time ?? '-'} s`,
        `NextPose window, frames ${n.start}-${n.end} (${fmt(n.start_time)}-${fmt(n.end_time)} s), blend time ${n.time}`);
    }
    const dr = add('drag');
    for (const g of (row.drags || []).slice(-1)) {
      span(dr, 'drag', g.start_time, g.end_time, d, 'drag',
        `Drag (trail), frames ${g.start}-${g.end} (${fmt(g.start_time)}-${fmt(g.end_time)} s)`);
    }
    const lp = add('loop');
    if (row.loop) {
      span(lp, 'loop', row.loop.start_time, row.loop.end_time, d, 'loop',
        `game loop, frames ${row.loop.start_frame}-${row.loop.end_frame} (${fmt(row.loop.start_time)}-${fmt(row.loop.end_time)} s)`);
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
