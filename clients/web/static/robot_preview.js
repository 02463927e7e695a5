// A robot run's preview data (issue 13): its workcell (/api/workcell, drawn
// by workcell.js) and its program's segments on the timeline
// (/api/robot_program: the program compiled again from Session.robot_run_of
// for Session.workcell, with each segment's ticks in the run).
import { getJson } from './api.js';

export const SEGMENT_KINDS = ['approach', 'fine', 'depart', 'gross', 'screw', 'wait'];

export class RobotPreview {
  // workcellOverride: the page's workcell=NAME parameter (draws a workcell
  // with any session); onError(text).
  constructor(workcellOverride, onError) {
    this.override = workcellOverride || '';
    this.onError = onError;
    this.workcell = null;  // WorkcellInfo
    this.program = null;   // /api/robot_program's answer
    this.session = null;
  }

  // Loads the workcell of `session` (resolves once it can be drawn) and
  // starts loading its program; `onProgram(program)` when that arrives.
  async load(session, onProgram) {
    this.session = session;
    this.workcell = null;
    this.program = null;
    const name = this.override || session.workcell;
    if (!name) return null;
    try {
      const info = await getJson(`/api/workcell?name=${encodeURIComponent(name)}`);
      if (this.session !== session) return null;  // another session was opened meanwhile
      this.workcell = info;
    } catch (e) {
      this.onError(`workcell ${name}: ${e.message}`);
      return null;
    }
    if (session.robot_run_of && session.workcell) {
      getJson(`/api/robot_program?session=${encodeURIComponent(session.id)}`)
        .then((p) => {
          if (this.session !== session) return;
          this.program = p;
          onProgram(p);
        })
        .catch((e) => this.onError(`robot program of session ${session.id}: ${e.message}`));
    }
    return this.workcell;
  }

  // The segment robot `robot` is in at program sample `sample`, or null.
  segmentAt(robot, sample) {
    const track = this.program && this.program.robots.find((r) => r.robot === robot);
    if (!track) return null;
    return track.segments.find((s) => sample >= Number(s.first_sample) && sample <= Number(s.last_sample)) || null;
  }

  // "kr5 gross (step 2)" per robot of a frame.
  label(frame) {
    return ((frame && frame.robots) || []).map((r) => {
      const s = this.segmentAt(r.robot, r.sample);
      return `${r.robot} ${s ? `${s.kind}${s.step >= 0 ? ` (step ${s.step})` : ''}` : `sample ${r.sample}`}`;
    }).join(' · ');
  }

  // One row per robot under the scrub bar: each segment the run reached, from
  // its first to its last tick, coloured by kind; a click seeks to its start.
  drawTimeline(box, lastTick, seek) {
    box.replaceChildren();
    this.shown = [];
    if (!this.program || !lastTick) return;
    for (const track of this.program.robots) {
      const row = document.createElement('div');
      row.className = 'segrow';
      row.title = track.robot;
      for (const s of track.segments) {
        const a = Number(s.first_tick), b = Number(s.last_tick);
        if (a < 0) continue;
        const span = document.createElement('span');
        span.className = `seg ${s.kind}`;
        span.style.left = `${(100 * a) / lastTick}%`;
        span.style.width = `${Math.max(0.2, (100 * (b - a + 1)) / lastTick)}%`;
        span.title = `${track.robot}: ${s.kind}${s.step >= 0 ? ` step ${s.step}` : ''}, ticks ${a}–${b}` +
          (s.kind === 'gross' && !s.collision_checked ? ' (not collision-checked)' : '') + (s.note ? ` — ${s.note}` : '');
        span.onclick = () => seek(a);
        row.append(span);
        this.shown.push({ robot: track.robot, kind: s.kind, step: s.step, first_tick: a, last_tick: b });
      }
      box.append(row);
    }
  }
}
