// The robot preview (issue 13 item 5) in Chromium against a real capture
// server and bridge: the replay of a robot-run session draws the workcell's
// robot, and at two scrubbed ticks every link's pose in the page's scene
// graph equals RobotKinematics::LinkPoses of the stored joint state to 1e-6,
// the poses at the two ticks differing. Also the preview's routes: the
// workcell with its chain and link meshes, and errors naming the parameter.
//
// The session: tests/web/robot_run_fixture.cc writes it through the storage
// layer into the server's SQLite file before the server starts (a seeded
// joint sweep within the limits, not a program run by the server): the robot
// run (`democap robot run`) is built on another branch, and on this one
// nothing stores Session.workcell, so the page is given the workcell by its
// workcell= parameter. After merging, replay a run made through the server
// and drop workcell= (the page then reads Session.workcell).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import {
  BIN, SRC, freePort, launchBrowser, probe, robotFixture, startBridge, startServer, tempDir, until,
} from './harness.mjs';

const CELL = path.join(SRC, 'server/workcells/kr5-cell');
const TICKS = 250;
const imgDir = process.env.DEMOCAP_UPDATE_DOCS_IMG === '1'
  ? path.join(SRC, 'docs/img')
  : path.join(BIN, 'web-screenshots');

let dir, serverPort, webPort, server, bridge, browser, page, session;
const viewer = (fn, arg) => page.evaluate(fn, arg);
const api = async (p) => {
  const res = await fetch(`http://127.0.0.1:${webPort}${p}`);
  return { status: res.status, body: await res.json() };
};

before(async () => {
  dir = tempDir('robot');
  session = await robotFixture('write', path.join(dir, 'democap.db'), CELL, TICKS);
  assert.match(session, /^[0-9]+$/);
  serverPort = await freePort();
  webPort = await freePort();
  server = await startServer(dir, serverPort);
  bridge = await startBridge(serverPort, webPort);
  browser = await launchBrowser();
  page = await browser.newPage({ viewport: { width: 1280, height: 760 } });
  page.on('pageerror', (e) => console.log(`page error: ${e.message}`));
  fs.mkdirSync(imgDir, { recursive: true });
});

after(async () => {
  if (browser) await browser.close();
  for (const p of [bridge, server]) if (p) await p.stop('SIGKILL');
  fs.rmSync(dir, { recursive: true, force: true });
});

test('the workcell route gives each robot its chain and link meshes; errors name the parameter', async () => {
  const { status, body } = await api('/api/workcell?name=kr5-cell');
  assert.equal(status, 200);
  assert.equal(body.name, 'kr5-cell');
  const [kr5] = body.robot_info;
  assert.equal(kr5.name, 'kr5');
  assert.equal(kr5.links[0].position_index, -1, 'the base link has no joint');
  const movable = kr5.links.filter((l) => l.position_index >= 0);
  assert.deepEqual(movable.map((l) => l.position_index), kr5.joints.map((_, i) => i), 'one link per joint, in order');
  assert.deepEqual(movable.map((l) => l.joint), kr5.joints.map((j) => j.name));
  // The chain's root is the URDF's `world` (no visual), fixed to base_link.
  assert.equal(kr5.links[0].name, 'world');
  assert.equal(kr5.links[0].vertices_m.length, 0);
  for (const l of kr5.links.slice(1)) {
    assert.ok(l.vertices_m.length > 100 && l.indices.length % 3 === 0, `link ${l.name}: a mesh (${l.vertices_m.length} vertices)`);
    assert.ok(l.indices.every((i) => i < l.vertices_m.length), `link ${l.name}: indices in range`);
  }
  const bad = await api('/api/workcell?name=nope');
  assert.equal(bad.status, 404);
  assert.equal(bad.body.param, 'name');
  assert.match(bad.body.error, /nope/);
  const notRun = await api(`/api/robot_program?session=${session}`);
  assert.equal(notRun.status, 409);
  assert.equal(notRun.body.param, 'session');
  assert.match(notRun.body.error, /not a robot run/);
});

test('replay: at two scrubbed ticks the links in the scene graph are FK of the stored joint states', async () => {
  await page.goto(`http://127.0.0.1:${webPort}/?mode=replay&session=${session}&tick=0&workcell=kr5-cell&maxfps=10`);
  await until('the replay and its workcell loaded', async () => {
    const s = await viewer(() => ({ r: democapViewer.replay(), w: democapViewer.workcell(), n: democapViewer.robots().length }));
    return s.r && s.r.loaded && s.w === 'kr5-cell' && s.n === 1;
  }, 30000);
  assert.deepEqual(await viewer(() => democapViewer.errors()), []);
  // The table: kr5-cell's half extents 0.4 x 0.02 x 0.3 m, top at y = 0 of
  // the fixture (the world here: fixture_pose is the identity).
  const { table, obstacles } = await viewer(() => democapViewer.workcellObjects());
  const near = (a, b) => a.every((v, i) => Math.abs(v - b[i]) < 1e-6);  // float32 geometry
  assert.ok(near(table.size, [0.8, 0.04, 0.6]) && near(table.center, [0, -0.02, 0]), `table ${JSON.stringify(table)}`);
  assert.deepEqual(obstacles, []);
  const shownAt = {};
  for (const n of [60, 170]) {
    await page.$eval('#scrub', (el, v) => { el.value = String(v); el.dispatchEvent(new Event('input', { bubbles: true })); }, n);
    await until(`tick ${n} shown`, async () => (await viewer(() => democapViewer.tick())) === n);
    const [stored] = await probe(serverPort, 'frames', session, String(n), String(n));
    assert.equal(Number(stored.tick), n);
    const q = stored.robots[0].position;
    assert.equal(stored.robots[0].robot, 'kr5');
    const want = JSON.parse(await robotFixture('fk', CELL, 'kr5', ...q)).links;
    const [shown] = await viewer(() => democapViewer.robots());
    assert.equal(shown.robot, 'kr5');
    assert.deepEqual(shown.q, q, 'the page holds the stored joint values exactly');
    assert.deepEqual(shown.links.map((l) => l.name), want.map((l) => l.name));
    let worst = 0;
    shown.links.forEach((l, i) => l.T.forEach((v, k) => { worst = Math.max(worst, Math.abs(v - want[i].T[k])); }));
    console.log(`tick ${n}: largest difference of T_cell_link from LinkPoses ${worst}`);
    assert.ok(worst <= 1e-6, `tick ${n}: largest difference ${worst}`);
    shownAt[n] = shown.links;
  }
  // The two ticks differ: every link from the first joint on is posed
  // differently, the flange by more than a centimetre; world and base_link
  // (fixed to it) stay.
  const diff = (a, b) => Math.max(...a.T.map((v, k) => Math.abs(v - b.T[k])));
  const [a, b] = [shownAt[60], shownAt[170]];
  const chain = (await api('/api/workcell?name=kr5-cell')).body.robot_info[0].links;
  const firstMoving = chain.findIndex((l) => l.position_index >= 0);
  assert.equal(firstMoving, 2);
  for (let i = 0; i < a.length; ++i) {
    if (i < firstMoving) assert.equal(diff(a[i], b[i]), 0, `link ${a[i].name} does not move`);
    else assert.ok(diff(a[i], b[i]) > 1e-3, `link ${a[i].name} moved`);
  }
  const flange = a.length - 1;
  const moved = Math.hypot(a[flange].T[3] - b[flange].T[3], a[flange].T[7] - b[flange].T[7], a[flange].T[11] - b[flange].T[11]);
  assert.ok(moved > 0.01, `the flange moved ${moved} m`);
  await page.screenshot({ path: path.join(imgDir, 'web-robot.png') });
});

test('live: joint values between two states are interpolated linearly, a robot missing from the later state is held', async () => {
  const got = await viewer(async () => {
    const { interpolate } = await import('./live.js');
    const frame = (q, robots) => ({ tick: 0, parts: [], hands: [], robots: robots || [{ robot: 'kr5', q, sample: 5, gripper_m: 0.04 }] });
    const a = frame([0, 1, -1, 0.5, 2, -2]), b = frame([1, 1, 1, 0.5, -2, -1]);
    return {
      mid: interpolate(a, b, 0.25).robots[0],
      held: interpolate(a, frame(null, []), 0.5).robots[0],
    };
  });
  assert.deepEqual(got.mid.q, [0.25, 1, -0.5, 0.5, 1, -1.75]);
  assert.equal(got.mid.sample, 5, 'the earlier state\'s sample');
  assert.deepEqual(got.held.q, [0, 1, -1, 0.5, 2, -2]);
});
