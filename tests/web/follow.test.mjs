// The web viewer follows the server's recommended view (issue 14): a live
// synthetic capture of the `reach` assembly with a hand mapping, in
// Chromium. The camera's distance to its target shrinks while a hand is in
// fine motion (position control near its work) and grows in gross motion
// (velocity control across the table); a user drag stops the following
// (the button to hand control back appears) until the button is pressed.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { DEMOCAP, freePort, launchBrowser, startBridge, startServer, tempDir, until } from './harness.mjs';
import { spawn } from 'node:child_process';
import fs from 'node:fs';

let dir, serverPort, webPort, server, bridge, browser, page, rec;
const viewer = (fn, arg) => page.evaluate(fn, arg);

before(async () => {
  dir = tempDir('follow');
  serverPort = await freePort();
  webPort = await freePort();
  server = await startServer(dir, serverPort);
  bridge = await startBridge(serverPort, webPort);
  browser = await launchBrowser();
  page = await browser.newPage({ viewport: { width: 1280, height: 760 } });
  page.on('pageerror', (e) => console.log(`page error: ${e.message}`));
});

after(async () => {
  if (rec && rec.exitCode === null) rec.kill('SIGKILL');
  if (browser) await browser.close();
  for (const p of [bridge, server]) if (p) await p.stop('SIGKILL');
  fs.rmSync(dir, { recursive: true, force: true });
});

test('live: the camera follows the recommended view, close in fine motion, far in gross; a drag stops it until the button', async () => {
  await page.goto(`http://127.0.0.1:${webPort}/?mode=live&maxfps=25`);
  await until('the page to wait for a live session', async () => (await viewer(() => democapViewer.status()))?.state === 'waiting');
  rec = spawn(DEMOCAP, ['record', '--assembly', 'reach', '--source', 'synthetic:reach', '--hand-mapping',
    '--speed', '2', '--server', `127.0.0.1:${serverPort}`], { stdio: 'ignore' });
  const cam = () => viewer(() => democapViewer.camera());
  await until('a recommended view', async () => (await cam()).recommended !== null, 20000);
  // Runs of one recommended mode: within a fine (position) run the distance
  // never grows, within a gross (velocity) run it never shrinks (it eases
  // towards the close-up's 0.35 m or the workspace's 1.6 m). Done once a
  // fine run after a gross one has shrunk by 0.3 m and the gross run after
  // it has grown by 0.3 m. (At speed 2 a fine run lasts 0.5-1 s: the
  // camera gets to 0.7-1.0 m of its close-up, not all the way.)
  let mode = null, entry = 0, prev = 0, farthest = 0, shrank = 0, grew = 0;
  const runs = [];
  await until('a fine run that shrinks, then a gross run that grows', async () => {
    const c = await cam();
    if (c.recommended !== mode) {
      runs.push(`${c.recommended} from ${c.distance.toFixed(2)}`);
      mode = c.recommended;
      entry = prev = c.distance;
    }
    if (mode === 'position') {
      assert.ok(c.distance <= prev + 1e-9, `fine motion: the camera went back from ${prev} to ${c.distance} m`);
      if (farthest > 1.2) shrank = Math.max(shrank, entry - c.distance);
    } else if (mode === 'velocity') {
      assert.ok(c.distance >= prev - 1e-9, `gross motion: the camera came in from ${prev} to ${c.distance} m`);
      farthest = Math.max(farthest, c.distance);
      if (shrank > 0.3) grew = Math.max(grew, c.distance - entry);
    }
    prev = c.distance;
    return shrank > 0.3 && grew > 0.3;
  }, 60000, 20);
  console.log(`runs: ${runs.join(', ')}; shrank ${shrank.toFixed(2)} m, grew ${grew.toFixed(2)} m`);
  assert.ok(farthest > 1.2, `gross motion: the camera ${farthest.toFixed(2)} m from its target (workspace 1.6)`);

  // A drag on the canvas: the user has the camera now.
  const box = await page.locator('#canvas').boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 120, box.y + box.height / 2 + 30, { steps: 8 });
  await page.mouse.up();
  const dragged = await cam();
  assert.equal(dragged.following, false);
  assert.equal(await page.locator('#follow-view').isVisible(), true);
  // It stays where the user left it while the recommended view moves on.
  let moved = false;
  await until('the recommended view to move on', async () => {
    const c = await cam();
    assert.ok(Math.abs(c.distance - dragged.distance) < 1e-6, `camera moved by itself: ${c.distance} vs ${dragged.distance}`);
    moved = Math.abs(c.recommendedDistance - dragged.recommendedDistance) > 0.05;
    return moved;
  }, 60000, 40);
  await page.locator('#follow-view').click();
  await until('following again', async () => {
    const c = await cam();
    return c.following && Math.abs(c.distance - c.recommendedDistance) < 1e-3;
  }, 5000);
  assert.equal(await page.locator('#follow-view').isVisible(), false);
});
