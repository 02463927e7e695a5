// The same page in Debian's Firefox ESR (driven through WebDriver BiDi by
// puppeteer-core, windowed on Xvfb): a live synthetic airplane session shows
// every part and its tick advances, guidance arrows follow the colour rule,
// and a replay scrubbed to tick N holds the stored poses (GetFrames, 1e-6).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import {
  arrowColor, freePort, launchFirefox, probe, record, sleep, startBridge, startServer, tempDir, until,
} from './harness.mjs';

let dir, serverPort, webPort, server, bridge, firefox, page, assembly, rec;
const colorOf = new Map();
const viewer = (fn, ...args) => page.evaluate(fn, ...args);

before(async () => {
  dir = tempDir('firefox');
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
  firefox = await launchFirefox();
  page = await firefox.browser.newPage();
  await page.setViewport({ width: 1280, height: 760 });
  page.on('pageerror', (e) => console.log(`page error: ${e.message}`));
});

after(async () => {
  if (firefox) await firefox.close();
  for (const p of [rec, bridge, server]) if (p) await p.stop('SIGKILL');
  fs.rmSync(dir, { recursive: true, force: true });
});

test('firefox: live parts, advancing tick, arrows by the colour rule', async () => {
  await page.goto(`http://127.0.0.1:${webPort}/?mode=live&maxfps=25`);
  await until('the page to wait for a live session', async () => (await viewer(() => democapViewer.status()))?.state === 'waiting');
  const ua = await viewer(() => navigator.userAgent);
  assert.match(ua, /Firefox\//);
  console.log(`browser: ${ua}`);
  rec = record(serverPort, ['--speed', '2']);
  await until('every part drawn', async () => {
    const p = await viewer(() => democapViewer.parts());
    return p.length === assembly.instances.length && p.every((x) => x.visible);
  });
  const t1 = await until('a first tick', () => viewer(() => democapViewer.tick()));
  await sleep(1000);
  assert.ok((await viewer(() => democapViewer.tick())) > t1 + 10, 'the tick advances');
  let withArrows = 0;
  let done = false;
  rec.done.then(() => { done = true; }, () => { done = true; });
  while (!done) {
    const arrows = await viewer(() => democapViewer.arrows());
    if (arrows.length) ++withArrows;
    for (const a of arrows) assert.deepEqual(a.color, arrowColor(colorOf.get(a.from)), `arrow ${a.from}->${a.to}`);
    await sleep(50);
  }
  assert.ok(withArrows >= 5, `states with arrows: ${withArrows}`);
});

test('firefox: replay scrubbed to tick N shows the stored poses', async () => {
  const id = await rec.done;
  await page.goto(`http://127.0.0.1:${webPort}/?mode=replay&session=${id}&maxfps=25`);
  await until('the replay to load', async () => (await viewer(() => democapViewer.replay()))?.loaded);
  const N = Math.floor((await viewer(() => democapViewer.replay())).lastTick / 2);
  await page.$eval('#scrub', (el, n) => { el.value = String(n); el.dispatchEvent(new Event('input', { bubbles: true })); }, N);
  await until(`tick ${N} shown`, async () => (await viewer(() => democapViewer.tick())) === N);
  const [stored] = await probe(serverPort, 'frames', id, String(N), String(N));
  const shown = new Map((await viewer(() => democapViewer.parts())).map((p) => [p.name, p]));
  let worst = 0;
  for (const sp of stored.parts) {
    const p = shown.get(sp.instance);
    const pos = sp.pose.position_m, q = sp.pose.orientation;
    const want = [pos.x || 0, pos.y || 0, pos.z || 0, q.w || 0, q.x || 0, q.y || 0, q.z || 0];
    [...p.position, ...p.quaternion].forEach((g, i) => { worst = Math.max(worst, Math.abs(g - want[i])); });
  }
  assert.ok(worst <= 1e-6, `largest pose difference ${worst}`);
});
