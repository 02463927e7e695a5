// The web viewer's replay against an archive (issue 18 item 4): a synthetic airplane recorded
// by a station (democap-server on an SQLite file), pushed by `democap sync` to a real PostgreSQL
// (democap-test-pg, tests/pg/pg_shell.cc), served by an archive server (`--db postgresql://…`,
// no trackers) through `democap view --web`: the page's session browser lists the archived
// session with its station, and scrubbing to a tick shows the archive's stored poses, which are
// the station's.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import {
  BIN, launchBrowser, probe, record, run, startBridge, startServer, tempDir, freePort, until,
} from './harness.mjs';

let dir, pg, station, archive, bridge, browser, page, url, recorded, stationPort, archivePort, webPort;
let skip = '';

before(async () => {
  dir = tempDir('archive-replay');
  pg = spawn(path.join(BIN, 'tests/pg/democap-test-pg'), [], { stdio: ['pipe', 'pipe', 'inherit'] });
  url = await new Promise((resolve) => {
    let out = '';
    pg.stdout.on('data', (d) => {
      out += d;
      if (out.includes('\n')) resolve(out.split('\n')[0].trim());
    });
    pg.on('exit', () => resolve(out.trim()));
  });
  if (url.startsWith('SKIP')) { skip = url; return; }
  assert.ok(url.startsWith('postgresql://'), url);
  stationPort = await freePort();
  station = await startServer(dir, stationPort);
  const rec = record(stationPort, ['--speed', '3']);
  recorded = await rec.done;
  await run('cli', ['sync', '--db', path.join(dir, 'democap.db'), '--to', url, '--station', 'web-station']);
  archivePort = await freePort();
  archive = await startServer(dir, archivePort, ['--db', url]);  // the last --db wins
  webPort = await freePort();
  bridge = await startBridge(archivePort, webPort);
  browser = await launchBrowser();
  page = await browser.newPage({ viewport: { width: 1280, height: 760 } });
  page.on('pageerror', (e) => console.log(`page error: ${e.message}`));
});

after(async () => {
  if (browser) await browser.close();
  for (const p of [bridge, archive, station]) if (p) await p.stop('SIGKILL');
  if (pg) { pg.stdin.end(); await new Promise((r) => (pg.exitCode !== null ? r() : pg.on('exit', r))); }
  fs.rmSync(dir, { recursive: true, force: true });
});

test('replay from the archive: the archived session is listed, its ticks show the station\'s poses', async (t) => {
  if (skip) { t.skip(skip); return; }
  const listed = JSON.parse(await run('cli', ['--json', 'session', 'list', '--server', `127.0.0.1:${archivePort}`]));
  const archived = (listed.sessions || []).find((s) => s.station === 'web-station' &&
    String(s.station_session_id ?? s.stationSessionId) === recorded);
  assert.ok(archived, `the archive lists station ${recorded}: ${JSON.stringify(listed).slice(0, 400)}`);
  await page.goto(`http://127.0.0.1:${webPort}/?mode=replay&maxfps=25`);
  const row = page.locator('#sessions tbody tr', { hasText: 'ended' }).first();
  await row.waitFor({ timeout: 10000 });
  await row.click();
  await until('the replay to load', async () => (await page.evaluate(() => democapViewer.replay()))?.loaded);
  const info = await page.evaluate(() => democapViewer.replay());
  assert.equal(info.id, archived.id);
  for (const n of [Math.floor(info.lastTick / 2), info.lastTick]) {
    await page.evaluate((k) => democapViewer.seek(k), n);
    await until(`tick ${n} shown`, async () => (await page.evaluate(() => democapViewer.tick())) === n);
    const [fromArchive] = await probe(archivePort, 'frames', archived.id, String(n), String(n));
    const [fromStation] = await probe(stationPort, 'frames', recorded, String(n), String(n));
    assert.ok(fromArchive.parts.length >= 6, `tick ${n}: the airplane's parts stored`);
    assert.deepEqual(fromArchive.parts, fromStation.parts, `tick ${n}: the archive's stored parts are the station's`);
    const shown = new Map((await page.evaluate(() => democapViewer.parts())).map((p) => [p.name, p]));
    let worst = 0;
    for (const sp of fromArchive.parts) {
      const p = shown.get(sp.instance);
      assert.ok(p, `part ${sp.instance} in the scene`);
      const pos = sp.pose.position_m, q = sp.pose.orientation;
      const want = [pos.x || 0, pos.y || 0, pos.z || 0, q.w || 0, q.x || 0, q.y || 0, q.z || 0];
      [...p.position, ...p.quaternion].forEach((g, i) => { worst = Math.max(worst, Math.abs(want[i] - g)); });
    }
    assert.ok(worst <= 1e-6, `tick ${n}: largest pose difference ${worst}`);
  }
});
