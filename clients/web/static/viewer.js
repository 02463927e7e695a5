// The page: Live (follow a live session) and Replay (browse stored sessions,
// scrub their timeline). URL parameters: mode=live|replay, session=ID (live
// also "latest": the newest live session, followed from one to the next),
// tick=N (replay), maxfps=N (cap the drawing rate), decimation=N (live: every
// Nth tick only, for a slow link), workcell=NAME (draw that workcell with the
// session; default: a robot run's Session.workcell). window.democapViewer
// exposes the shown state to tests.
import { SceneView } from './scene.js';
import { LiveClient } from './live.js';
import { Replay } from './replay.js';
import { getJson } from './api.js';
import { AuthError, setToken, token } from './auth.js';
import { RobotPreview } from './robot_preview.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
// Without WebGL (no GPU and no software GL) the rest of the page still
// works: counters, banner, event log, timeline, with an error in the strip.
function makeView() {
  try {
    return new SceneView($('canvas'));
  } catch (e) {
    setTimeout(() => showError(`3D view unavailable: ${e.message}`), 0);
    const none = () => [];
    return { setAssembly() {}, setWorkcell() {}, apply() {}, render() {}, partsSnapshot: none, arrowsSnapshot: none,
      handsSnapshot: none, robotsSnapshot: none, parts: new Map(), controls: { target: { toArray: () => [0, 0, 0] } } };
  }
}
const view = makeView();
let mode = null, live = null, replay = null, shownTick = null, shownFrame = null;
const eventLog = [];
const robots = new RobotPreview(params.get('workcell'), (text) => showError(text));
const MAX_LOG = 300;

function showError(text) {
  const div = document.createElement('div');
  div.textContent = text;
  $('errors').prepend(div);
  while ($('errors').children.length > 3) $('errors').lastChild.remove();
  setTimeout(() => div.remove(), 30000);
}

function clearErrors() { $('errors').replaceChildren(); }

function setBanner(state, text) {
  const b = $('banner');
  b.hidden = !text;
  b.dataset.state = text ? state : 'ok';
  b.textContent = text || '';
}

// Events from the archive use protobuf's enum names; live ones the short form.
function normEvent(e) {
  const short = (v, prefix) => (typeof v === 'string' && v.startsWith(prefix) ? v.slice(prefix.length).toLowerCase() : v);
  const hand = short(e.hand, 'HAND_SIDE_');
  return { ...e, tick: Number(e.tick), kind: short(e.kind, 'EVENT_KIND_'), hand: hand === 'unspecified' ? undefined : hand };
}

function eventText(e) {
  return `t${e.tick} ${e.kind}` + (e.hand ? ` ${e.hand}` : '') + (e.part ? ` ${e.part}` : '') +
    (e.other_part ? ` + ${e.other_part}` : '') + (e.mate ? ` (${e.mate})` : '') + (e.detail ? ` — ${e.detail}` : '');
}

function logEvents(events, clickable) {
  const ol = $('events');
  for (const raw of events) {
    const e = normEvent(raw);
    eventLog.push(e);
    const li = document.createElement('li');
    li.className = e.kind;
    li.textContent = eventText(e);
    if (clickable) {
      li.style.cursor = 'pointer';
      li.onclick = () => replay && replay.seek(e.tick);
    }
    ol.prepend(li);
  }
  while (eventLog.length > MAX_LOG) eventLog.shift();
  while (ol.children.length > MAX_LOG) ol.lastChild.remove();
}

function resetLog() {
  eventLog.length = 0;
  $('events').replaceChildren();
}

function showTutorial(frame) {
  const t = frame && frame.tutorial;
  $('tutorial').hidden = !t;
  if (!t) return;
  const p = $('tutorial-text');
  p.replaceChildren(`Join ${t.part_a} and ${t.part_b}. `);
  if (t.media) {
    const a = document.createElement('a');
    a.href = t.media;
    a.textContent = t.media;
    a.target = '_blank';
    p.append('Cue: ', a);
  }
}

function setTabs() {
  for (const b of document.querySelectorAll('header nav button')) b.classList.toggle('active', b.dataset.mode === mode);
  $('browser').hidden = mode !== 'replay';
  $('timeline').hidden = mode !== 'replay' || !replay;
}

function setUrl(p) {
  const q = new URLSearchParams(p);
  history.replaceState(null, '', `${location.pathname}?${q}`);
}

function runLabel(s) {
  return s && s.robot_run_of ? ` · robot run of session ${s.robot_run_of} in ${s.workcell}` : '';
}

// A session's workcell into the view (none: cleared), its program's
// segments onto the timeline once compiled.
async function showRobots(session, lastTick) {
  $('segments').replaceChildren();
  const info = await robots.load(session, () => {
    if (replay) robots.drawTimeline($('segments'), replay.lastTick, (n) => replay && replay.seek(n));
  });
  if (robots.session !== session) return;  // a later session won
  view.setWorkcell(info);
  if (shownFrame) view.apply(shownFrame);
  $('segments').hidden = !info || lastTick === undefined;
}

function stopAll() {
  if (live) live.close();
  live = null;
  replay = null;
  shownTick = null;
  shownFrame = null;
  resetLog();
  clearErrors();
  setBanner('ok', '');
  showTutorial(null);
}

function liveStatus() {
  if (!live) return;
  const id = live.sessionInfo ? live.sessionInfo.id : live.session;
  if (!live.bridgeUp) setBanner('down', 'Viewer bridge (democap view --web) unreachable — reconnecting…');
  else if (live.serverUp === false)
    setBanner('down', `Capture server ${live.captureServer} unreachable — reconnecting… (${live.serverError})`);
  else if (live.state === 'waiting') setBanner('info', 'Connected to the capture server; waiting for a live session…');
  else if (live.state === 'ended') setBanner('info', `Session ${id} ended; its record is in Replay.`);
  else if (live.state === 'not-live')
    setBanner('info', `Session ${id} is not live (${String(live.sessionInfo.status).replace('SESSION_STATUS_', '').toLowerCase()}); its record is in Replay.`);
  else setBanner('ok', '');
  if (live.sessionInfo)
    $('session-label').textContent = `session ${live.sessionInfo.id} · ${live.sessionInfo.assembly || 'hands-only'}` +
      runLabel(live.sessionInfo);
}

function startLive(session) {
  stopAll();
  mode = 'live';
  setTabs();
  setUrl({ mode, session: session || 'latest' });
  $('session-label').textContent = session && session !== 'latest' ? `session ${session}` : 'newest live session';
  live = new LiveClient(session, {
    onAssembly: (asm) => view.setAssembly(asm),
    onSession: (s) => { resetLog(); liveStatus(); showRobots(s); },
    onEvents: (events) => logEvents(events, false),
    onStatus: liveStatus,
    onError: showError,
  }, Number(params.get('decimation')) || 1);
}

async function startReplay(id, tick) {
  stopAll();
  mode = 'replay';
  setUrl(id ? { mode, session: id, tick: tick || 0 } : { mode });
  setTabs();
  listSessions();
  if (!id) {
    $('session-label').textContent = 'choose a stored session';
    return;
  }
  const r = new Replay(id, {
    onAssembly: (asm) => view.setAssembly(asm),
    onSession: (s) => showRobots(s, Math.max(0, Number(s.frame_count) - 1)),
    onFrame: (f) => {
      view.apply(f);
      shownFrame = f;
      shownTick = f.tick;
      showTutorial(f);
      $('scrub').max = r.lastTick;
      $('scrub').value = f.tick;
      $('tick-label').textContent = `tick ${f.tick} / ${r.lastTick} · t ${(f.time_us / 1e6).toFixed(2)} s`;
      setUrl({ mode, session: id, tick: f.tick });
    },
    onEvents: (events) => { logEvents(events, true); drawMarkers(events, r); },
    onError: showError,
  });
  replay = r;
  setTabs();
  try {
    await r.load(tick);
    $('scrub').max = r.lastTick;
    $('session-label').textContent = `session ${id} · ${r.session.assembly || 'hands-only'} · ${r.session.status.replace('SESSION_STATUS_', '').toLowerCase()}` +
      runLabel(r.session);
    drawMarkers(r.events, r);
  } catch (e) {
    showError(`session ${id}: ${e.message}`);
  }
}

function drawMarkers(events, r) {
  const box = $('markers');
  box.replaceChildren();
  if (!r.lastTick) return;
  for (const raw of events) {
    const e = normEvent(raw);
    if (!['grasp', 'release', 'assembled', 'screw_done', 'refused', 'tutorial'].includes(e.kind)) continue;
    const s = document.createElement('span');
    s.className = e.kind;
    s.style.left = `${(100 * e.tick) / r.lastTick}%`;
    s.title = eventText(e);
    s.onclick = () => r.seek(e.tick);
    box.append(s);
  }
}

async function listSessions() {
  const form = new FormData($('filters'));
  const q = new URLSearchParams();
  for (const [k, v] of form) if (v) q.set(k, v);
  const tbody = $('sessions').querySelector('tbody');
  try {
    const r = await getJson(`/api/sessions?${q}`);
    tbody.replaceChildren();
    for (const s of r.sessions || []) {
      const tr = document.createElement('tr');
      const status = s.status.replace('SESSION_STATUS_', '').toLowerCase();
      for (const v of [s.id, status, s.assembly || '-', (s.created || '').replace('T', ' ').replace(/\..*Z|Z/, ''), s.frame_count]) {
        const td = document.createElement('td');
        td.textContent = v;
        tr.append(td);
      }
      if (replay && replay.id === s.id) tr.classList.add('selected');
      tr.title = status === 'live' ? 'watch live' : 'replay';
      tr.onclick = () => (status === 'live' ? startLive(s.id) : startReplay(s.id, 0));
      tbody.append(tr);
    }
  } catch (e) {
    showError(`sessions: ${e.message}`);
  }
}

$('filters').addEventListener('submit', (e) => { e.preventDefault(); listSessions(); });
$('tab-live').onclick = () => startLive('latest');
$('tab-replay').onclick = () => startReplay(null);
$('follow').onchange = (e) => { view.follow = e.target.checked; };
// The recommended view is followed until the user moves the camera; the
// button hands control back to it.
view.onUserMoved = () => { $('follow-view').hidden = false; };
$('follow-view').onclick = () => { view.resumeFollowing(); $('follow-view').hidden = true; };
$('play').onclick = () => {
  if (!replay) return;
  if (!replay.playing && replay.tick >= replay.lastTick) replay.seek(0);
  replay.playing = !replay.playing;
};
$('step-back').onclick = () => replay && replay.step(-1);
$('step-fwd').onclick = () => replay && replay.step(1);
$('speed').onchange = (e) => { if (replay) replay.speed = Number(e.target.value); };
$('scrub').addEventListener('input', (e) => {
  if (!replay) return;
  replay.playing = false;
  replay.seek(Number(e.target.value));
});

function counters() {
  if (live) {
    const c = live.counters;
    if (c.tick === null) return live.bridgeUp ? 'no state yet' : '';
    const lat = c.latency_ms === null ? '-' : c.latency_ms.toFixed(1);
    return `tick ${c.tick} · ${c.rate.toFixed(1)} Hz · latency ${lat} ms · dropped ${c.dropped} (bridge ${c.bridge_dropped}) · late ${c.lateness_ms.toFixed(1)} ms`;
  }
  if (replay && shownTick !== null) return `tick ${shownTick} · ${replay.playing ? `playing ${replay.speed}×` : 'paused'}`;
  return '';
}

function robotCounters() {
  const text = robots.label(shownFrame);
  return text ? ` · ${text}` : '';
}

// maxfps=N caps the drawing rate (a software-rendered page on a small
// machine competes with the capture for the CPU).
const minFrameMs = params.get('maxfps') > 0 ? 1000 / Number(params.get('maxfps')) : 0;
let lastT = performance.now(), lastCounters = 0;
function frameLoop(t) {
  if (t - lastT < minFrameMs - 1) {
    requestAnimationFrame(frameLoop);
    return;
  }
  const dt = Math.min(0.1, (t - lastT) / 1000);
  lastT = t;
  view.recommended = live ? live.recommended : null;
  if (live) {
    const cur = live.current(performance.now());
    if (cur) {
      view.apply(cur.frame);
      shownFrame = cur.frame;
      shownTick = cur.shownTick;
      showTutorial(cur.frame);
    }
  }
  if (replay) replay.update(dt);
  $('play').textContent = replay && replay.playing ? 'pause' : 'play';
  if (t - lastCounters > 100) {
    $('counters').textContent = counters() + robotCounters();
    lastCounters = t;
  }
  view.render(dt);
  requestAnimationFrame(frameLoop);
}
requestAnimationFrame(frameLoop);

window.democapViewer = {
  mode: () => mode,
  tick: () => shownTick,
  parts: () => view.partsSnapshot(),
  arrows: () => view.arrowsSnapshot(),
  hands: () => view.handsSnapshot(),
  bodies: () => (view.bodiesSnapshot ? view.bodiesSnapshot() : []),
  robots: () => view.robotsSnapshot(),
  workcell: () => (robots.workcell ? robots.workcell.name : null),
  workcellObjects: () => (view.workcell ? view.workcell.objects() : null),
  program: () => robots.program,
  segments: () => (robots.shown || []).slice(),
  segmentAt: (robot, sample) => robots.segmentAt(robot, sample),
  tutorial: () => (shownFrame && shownFrame.tutorial) || null,
  events: () => eventLog.slice(),
  errors: () => [...$('errors').children].map((e) => e.textContent),
  banner: () => ($('banner').hidden ? '' : $('banner').textContent),
  status: () => (live ? { bridge: live.bridgeUp, server: live.serverUp, state: live.state,
    session: live.sessionInfo ? live.sessionInfo.id : null } : null),
  counters: () => (live ? { ...live.counters } : null),
  camera: () => ({ zoomedIn: !!view.zoomedIn, target: view.controls.target.toArray(),
    distance: view.camera.position.distanceTo(view.controls.target), fov: view.camera.fov,
    following: !view.userMoved, recommended: view.recommended ? view.recommended.mode : null,
    recommendedDistance: view.recommended ? view.recommended.distance : null }),
  replay: () => (replay ? { id: replay.id, loaded: !!replay.loaded, tick: replay.tick, lastTick: replay.lastTick,
    playing: replay.playing } : null),
  seek: (n) => (replay ? replay.seek(n) : Promise.reject(new Error('not in replay mode'))),
};

// A bridge with --web-tokens refuses every /api/ request without a token:
// ask for one (kept for this tab, auth.js) and say why before anything else.
function askToken(reason) {
  const form = $('login');
  form.hidden = false;
  $('login-reason').textContent = (token() ? 'The token was refused: ' : 'This viewer needs a token: ') + reason;
  showError(reason);
  $('token').focus();
}
$('login').addEventListener('submit', (e) => {
  e.preventDefault();
  setToken($('token').value);
  location.reload();
});
window.democapViewer.login = () => ({ asked: !$('login').hidden, reason: $('login-reason').textContent });

async function start() {
  try {
    await getJson('/api/config');
  } catch (e) {
    // Other failures (bridge or capture server away) are shown by the modes.
    if (e instanceof AuthError) return askToken(e.message);
  }
  if (params.get('mode') === 'replay') startReplay(params.get('session'), Number(params.get('tick') || 0));
  else startLive(params.get('session') || 'latest');
}
start();
