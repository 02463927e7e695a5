// The web viewer in a real browser against a real capture server: a live
// synthetic airplane session (every part shown, the tick advances, part
// colours on screen, guidance arrows by the colour rule while a part is held
// and gone once released), replay of the stored session scrubbed to a tick
// (scene graph poses equal GetFrames), and the capture server stopped and
// restarted (the page says so and follows the next session), and the
// tutorial cue panel while both hands hold a part. Writes web-live.png,
// web-replay.png and web-tutorial.png into the build tree (web-screenshots/),
// or into docs/img/ with DEMOCAP_UPDATE_DOCS_IMG=1 (how the docs' are made).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import {
  BIN, SRC, arrowColor, countShades, endSession, freePort, launchBrowser, newSession, probe, record, sleep,
  startBridge, startServer, tempDir, twoHandPick, until,
} from './harness.mjs';

let dir, serverPort, webPort, server, bridge, browser, page, assembly, recorded;
const procs = [];
const colorOf = new Map();  // instance -> [r, g, b] of its class
const imgDir = process.env.DEMOCAP_UPDATE_DOCS_IMG === '1'
  ? path.join(SRC, 'docs/img')
  : path.join(BIN, 'web-screenshots');
const HAND_OUTLINE = { left: '#ff8c1a', right: '#d03cff', both: '#ffffff' };  // scene.js HAND_COLORS

const viewer = (fn, arg) => page.evaluate(fn, arg);

before(async () => {
  dir = tempDir('viewer');
  serverPort = await freePort();
  webPort = await freePort();
  server = await startServer(dir, serverPort);
  bridge = await startBridge(serverPort, webPort);
  [assembly] = await probe(serverPort, 'assembly', 'airplane');
  const classes = new Map(assembly.classes.map((c) => [c.name, c]));
  for (const i of assembly.instances) {
    const c = classes.get(i.part_class).color || {};
    colorOf.set(i.name, [c.r || 0, c.g || 0, c.b || 0]);
  }
  browser = await launchBrowser();
  page = await browser.newPage({ viewport: { width: 1280, height: 760 } });
  page.on('pageerror', (e) => console.log(`page error: ${e.message}`));
  fs.mkdirSync(imgDir, { recursive: true });
});

after(async () => {
  if (browser) await browser.close();
  for (const p of [...procs, bridge, server]) if (p) await p.stop('SIGKILL');
  fs.rmSync(dir, { recursive: true, force: true });
});

test('live: every part of the airplane shown, the tick advances, part colours on screen, arrows by the colour rule while held', async () => {
  await page.goto(`http://127.0.0.1:${webPort}/?mode=live&maxfps=25`);
  await until('the page to wait for a live session', async () => (await viewer(() => democapViewer.status()))?.state === 'waiting');
  let rec = record(serverPort, ['--speed', '2']);
  procs.push(rec);

  const parts = await until('every part drawn', async () => {
    const p = await viewer(() => democapViewer.parts());
    return p.length === assembly.instances.length && p.every((x) => x.visible) && p;
  });
  assert.deepEqual(parts.map((p) => p.name).sort(), assembly.instances.map((i) => i.name).sort());
  const first = await until('a first tick', () => viewer(() => democapViewer.tick() !== null && performance.now()));

  // Sample the shown state every 40 ms through the demonstration: arrows
  // only while a part is held, each from a held body in the rule's colour at
  // alpha 0.5, gone after a release. Along the way: the tick rate over 2 s
  // of page time, and a screenshot for the part colours.
  let withArrows = 0, releasedClear = 0, sawRelease = false, liveShot = false, shotCandidates = 0;
  let zoomedIn = false, colours = null, rate = null, contactStates = 0, mergedStates = 0;
  const samples = [];
  const enough = () => sawRelease && withArrows >= 10 && releasedClear >= 5 && liveShot;
  let attempts = 1, recDone = rec.done.then((id) => { recorded = id; });
  for (;;) {
    if (recorded !== undefined) {
      // The demonstrator may give up a step on a loaded machine (the session
      // ends early): then one more demonstration, at most twice.
      if (enough() || attempts === 3) break;
      console.log(`note: demonstration ${attempts} ended before the states needed; recording another`);
      ++attempts;
      recorded = undefined;
      rec = record(serverPort, ['--speed', '2']);
      procs.push(rec);
      recDone = rec.done.then((id) => { recorded = id; });
    }
    const s = await viewer(() => ({ t: performance.now(), tick: democapViewer.tick(), parts: democapViewer.parts(),
      arrows: democapViewer.arrows(), events: democapViewer.events().map((e) => e.kind),
      camera: democapViewer.camera(), counters: democapViewer.counters(), hands: democapViewer.hands(),
      bodies: democapViewer.bodies() }));
    samples.push(s);
    zoomedIn ||= s.camera.zoomedIn;
    // Rate: from 1.2 s after the first state (past the burst queued while the
    // page built the meshes) over 2 s; the page may stall and catch up.
    if (!rate && s.t > first + 3200 && attempts === 1) {
      const a = samples.find((x) => x.t >= first + 1200 && x.tick !== null);
      rate = { hz: (s.tick - a.tick) / ((s.t - a.t) / 1000), from: a.tick, to: s.tick, ms: s.t - a.t, counters: s.counters };
    }
    if (!colours && s.t > first + 1500) {
      const shot = await page.screenshot();
      const chromatic = [...colorOf.entries()].filter(([, c]) => Math.max(...c) - Math.min(...c) > 60);
      const counts = await countShades(browser, shot, chromatic.map(([, c]) => c));
      colours = Object.fromEntries(chromatic.map(([n], i) => [n, counts[i]]));
    }
    const held = s.parts.filter((p) => p.grasped !== 'none');
    sawRelease ||= s.events.includes('release');
    // Held parts outlined in the holding hand's colour; fingers touching a
    // part highlighted; every merged body (parts sharing `body`) in one box.
    for (const p of held) assert.equal(p.outline, HAND_OUTLINE[p.grasped], `${p.name} outline`);
    for (const p of s.parts) if (p.grasped === 'none') assert.equal(p.outline, null, `${p.name} not held, outlined`);
    if (held.length && s.hands.some((h) => h.contacts.length >= 2)) ++contactStates;
    const groups = new Map();
    for (const p of s.parts) groups.set(p.body, [...(groups.get(p.body) || []), p.name]);
    const merged = [...groups.values()].filter((g) => g.length > 1).map((g) => g.sort().join('+')).sort();
    assert.deepEqual(s.bodies.map((b) => b.members.join('+')).sort(), merged, 'one box per merged body');
    if (merged.length) ++mergedStates;
    if (s.arrows.length) {
      ++withArrows;
      assert.ok(held.length > 0, 'arrows shown while no part is held');
      for (const a of s.arrows) {
        assert.deepEqual(a.color, arrowColor(colorOf.get(a.from)), `arrow ${a.from}->${a.to} colour`);
        assert.equal(a.opacity, 0.5);
        assert.equal(a.transparent, true);
        const body = s.parts.find((p) => p.name === a.from).body;
        assert.ok(held.some((p) => p.body === body), `arrow from ${a.from}, which no hand holds`);
      }
      // The screenshot for the docs: some way into carrying a part while an
      // assembled sub-assembly (one merged body) lies on the table.
      if (held.length && s.parts.some((p) => p.body !== p.name && p.grasped === 'none')) ++shotCandidates;
      if (!liveShot && shotCandidates >= 10) {
        await page.screenshot({ path: path.join(imgDir, 'web-live.png') });
        liveShot = true;
      }
    } else if (sawRelease && held.length === 0) {
      ++releasedClear;
    }
    await sleep(40);
  }
  await recDone;
  assert.ok(rate, 'the first demonstration lasted 3.2 s');
  assert.ok(rate.hz > 35 && rate.hz < 65, `shown tick went from ${rate.from} to ${rate.to} in ${rate.ms.toFixed(0)} ms`);
  assert.ok(rate.counters.rate > 35 && rate.counters.rate < 65, `rate counter ${rate.counters.rate} Hz`);
  assert.ok(rate.counters.latency_ms >= 0 && rate.counters.latency_ms < 200, `latency ${rate.counters.latency_ms} ms`);
  const present = Object.entries(colours).filter(([, n]) => n >= 200);
  assert.ok(present.length >= 3, `pixels of shades of the part colours on screen: ${JSON.stringify(colours)}`);
  assert.ok(withArrows >= 10, `states with arrows: ${withArrows}`);
  assert.ok(contactStates >= 5, `states with a held part and two fingers highlighted: ${contactStates}`);
  assert.ok(mergedStates >= 5, `states with a merged body: ${mergedStates}`);
  assert.ok(releasedClear >= 5, `states after a release without arrows: ${releasedClear}`);
  const kinds = samples[samples.length - 1].events;
  assert.ok(kinds.includes('grasp') && kinds.includes('release'), `event log: ${kinds}`);
  assert.ok(liveShot, 'a live screenshot with arrows was taken');
  assert.ok(zoomedIn, 'the camera moved in during fine motion (a held part nearly still) at least once');
  // The session ended: the page waits for the next one, with no error shown.
  await until('waiting for the next session', async () => (await viewer(() => democapViewer.status())).state === 'waiting', 5000);
  assert.deepEqual(await viewer(() => democapViewer.errors()), []);
});

test('replay: the session browser lists the stored session; scrubbing to tick N shows the stored poses', async () => {
  assert.ok(recorded, 'a recorded session');
  await page.goto(`http://127.0.0.1:${webPort}/?mode=replay&maxfps=25`);
  const row = page.locator('#sessions tbody tr', { hasText: 'ended' }).first();
  await row.waitFor({ timeout: 10000 });
  await row.click();
  await until('the replay to load', async () => (await viewer(() => democapViewer.replay()))?.loaded);
  const info = await viewer(() => democapViewer.replay());
  assert.equal(info.id, recorded);
  // A tick where a part is held and moving: the middle of the second grasp.
  const events = (await viewer(() => democapViewer.events())).filter((e) => e.kind === 'grasp').map((e) => e.tick).sort((a, b) => a - b);
  assert.ok(events.length >= 2, `grasps in the record: ${events}`);
  const N = events[1] + 17;
  await page.$eval('#scrub', (el, n) => { el.value = String(n); el.dispatchEvent(new Event('input', { bubbles: true })); }, N);
  await until(`tick ${N} shown`, async () => (await viewer(() => democapViewer.tick())) === N);
  const compare = async (n) => {
    const [stored] = await probe(serverPort, 'frames', recorded, String(n), String(n));
    assert.equal(Number(stored.tick), n);
    const shown = new Map((await viewer(() => democapViewer.parts())).map((p) => [p.name, p]));
    let worst = 0;
    for (const sp of stored.parts) {
      const p = shown.get(sp.instance);
      assert.ok(p, `part ${sp.instance} in the scene`);
      const pos = sp.pose.position_m, q = sp.pose.orientation;
      const want = [pos.x || 0, pos.y || 0, pos.z || 0, q.w || 0, q.x || 0, q.y || 0, q.z || 0];
      const got = [...p.position, ...p.quaternion];
      want.forEach((w, i) => { worst = Math.max(worst, Math.abs(w - got[i])); });
      assert.equal(p.grasped, (sp.grasped_by || 'GRASP_HOLDER_NONE').replace('GRASP_HOLDER_', '').toLowerCase());
    }
    assert.ok(worst <= 1e-6, `tick ${n}: largest pose difference ${worst}`);
    return worst;
  };
  const worst = await compare(N);
  console.log(`tick ${N}: largest difference from GetFrames ${worst}`);
  await page.click('#step-fwd');
  await until(`tick ${N + 1} shown`, async () => (await viewer(() => democapViewer.tick())) === N + 1);
  await compare(N + 1);
  // A tick in a later chunk of frames (chunks are 500 ticks) and back.
  await viewer((n) => democapViewer.seek(n), info.lastTick);
  await compare(info.lastTick);
  await viewer((n) => democapViewer.seek(n), N);
  await page.screenshot({ path: path.join(imgDir, 'web-replay.png') });
  // Play advances the shown tick.
  await page.click('#play');
  await sleep(500);
  assert.ok((await viewer(() => democapViewer.tick())) > N + 5, 'play advances');
  await page.click('#play');
});

test('capture server stopped: the page says so, and reconnects when it returns', async () => {
  await page.goto(`http://127.0.0.1:${webPort}/?mode=live&maxfps=25`);
  await until('connected, waiting', async () => (await viewer(() => democapViewer.status()))?.state === 'waiting');
  await server.stop('SIGKILL');
  const banner = await until('the disconnected banner', async () => {
    const b = await viewer(() => democapViewer.banner());
    return b.includes('unreachable') && b;
  }, 10000);
  assert.match(banner, new RegExp(`Capture server 127.0.0.1:${serverPort} unreachable`));
  assert.equal((await viewer(() => democapViewer.status())).server, false);
  server = await startServer(dir, serverPort);
  await until('the banner to clear after the restart', async () => {
    const s = await viewer(() => democapViewer.status());
    return s.server === true && !(await viewer(() => democapViewer.banner())).includes('unreachable');
  }, 10000);
  const rec = record(serverPort, ['--speed', '2']);
  procs.push(rec);
  const id = await until('the next live session followed', async () => {
    const s = await viewer(() => democapViewer.status());
    return s.state === 'live' && s.session !== recorded && s.session;
  }, 15000);
  const t1 = await until('its ticks', () => viewer(() => democapViewer.tick()));
  await sleep(600);
  assert.ok((await viewer(() => democapViewer.tick())) > t1, 'the tick advances after reconnecting');
  assert.equal(await rec.done, id);
});

test('tutorial cue: shown in its panel while two parts are held, gone after a release', async () => {
  const id = await newSession(serverPort);
  await page.goto(`http://127.0.0.1:${webPort}/?mode=live&session=${id}&maxfps=25`);
  await until('the session shown', async () => (await viewer(() => democapViewer.status()))?.state === 'live');
  const pick = twoHandPick(serverPort, id);
  procs.push(pick);
  const shown = await until('a tutorial cue', async () => {
    const s = await viewer(() => ({ cue: democapViewer.tutorial(), parts: democapViewer.parts(),
      panel: !document.getElementById('tutorial').hidden, text: document.getElementById('tutorial').textContent }));
    return s.cue && s;
  }, 20000);
  assert.deepEqual([shown.cue.part_a, shown.cue.part_b].sort(), ['body_lower', 'body_upper']);
  assert.equal(shown.cue.media, 'tutorials/airplane_bu_bl.mp4');
  assert.ok(shown.panel, 'the tutorial panel is visible');
  assert.match(shown.text, /Join body_lower and body_upper/);
  assert.match(shown.text, /tutorials\/airplane_bu_bl\.mp4/);
  const held = Object.fromEntries(shown.parts.map((p) => [p.name, p.grasped]));
  assert.equal(held.body_lower, 'left');
  assert.equal(held.body_upper, 'right');
  assert.deepEqual((await viewer(() => democapViewer.hands())).map((h) => h.side).sort(), ['left', 'right']);
  await sleep(300);
  await page.screenshot({ path: path.join(imgDir, 'web-tutorial.png') });
  await until('the cue gone after a release', async () => {
    const s = await viewer(() => ({ cue: democapViewer.tutorial(), panel: !document.getElementById('tutorial').hidden,
      events: democapViewer.events().map((e) => e.kind) }));
    return s.events.includes('release') && !s.cue && !s.panel;
  }, 20000);
  await pick.done;
  await endSession(serverPort, id);
});
