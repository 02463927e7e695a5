// The bridge's answers to bad requests: HTTP 4xx with a message that names
// the parameter; gRPC errors carried with their code; the page shows them.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import http from 'node:http';
import {
  endSession, freePort, launchBrowser, newSession, startBridge, startServer, tempDir, until,
} from './harness.mjs';

let dir, server, bridge, base, serverPort;

before(async () => {
  dir = tempDir('bad-input');
  serverPort = await freePort();
  server = await startServer(dir, serverPort);
  bridge = await startBridge(serverPort, await freePort());
  base = bridge.out.match(/web viewer at (http:\/\/\S+\/)/)[1];
});

after(async () => {
  for (const p of [bridge, server]) if (p) await p.stop('SIGKILL');
  fs.rmSync(dir, { recursive: true, force: true });
});

const cases = [
  ['api/session?id=424242', 404, 'id', /id: NOT_FOUND/],
  ['api/session', 400, 'id', /id: required/],
  ['api/frames?session=424242', 404, 'session', /session: NOT_FOUND/],
  ['api/frames?session=1&from=-3', 400, 'from', /from: must be a tick/],
  ['api/frames?session=1&from=10&to=5', 400, 'to', /to: must be a tick/],
  ['api/frames?session=1&from=0&to=5000', 400, 'to', /at most 1000 ticks/],
  ['api/frames?session=1&tick=3', 400, 'tick', /tick: unknown parameter/],
  ['api/events?session=424242', 404, 'session', /session: NOT_FOUND/],
  ['api/events?session=1&kinds=grasp,bogus', 400, 'kinds', /'bogus' is not an event kind/],
  ['api/sessions?status=asleep', 400, 'status', /'asleep' is not one of/],
  ['api/sessions?limit=0', 400, 'limit', /limit: must be an integer in 1\.\.1000/],
  ['api/sessions?since=yesterday', 400, 'since', /not a date/],
  ['api/sessions?limit=1&limit=2', 400, 'limit', /given more than once/],
  ['api/assembly?name=no-such-assembly', 404, 'name', /name: NOT_FOUND/],
  ['api/nothing', 404, undefined, /no such API path/],
];

for (const [url, status, param, message] of cases) {
  test(`GET /${url} -> ${status}`, async () => {
    const res = await fetch(base + url);
    assert.equal(res.status, status);
    const body = await res.json();
    assert.match(body.error, message);
    if (param) assert.equal(body.param, param);
  });
}

test('a WebSocket with a bad parameter is refused with 400', async () => {
  const { status, body } = await new Promise((resolve, reject) => {
    const req = http.get(`${base}api/live?decimation=99`, { headers: { Connection: 'Upgrade', Upgrade: 'websocket',
      'Sec-WebSocket-Version': '13', 'Sec-WebSocket-Key': 'dGhlIHNhbXBsZSBub25jZQ==' } }, (res) => {
      let text = '';
      res.on('data', (d) => { text += d; });
      res.on('end', () => resolve({ status: res.statusCode, body: JSON.parse(text) }));
    });
    req.on('upgrade', () => reject(new Error('upgraded despite a bad parameter')));
    req.on('error', reject);
  });
  assert.equal(status, 400);
  assert.match(body.error, /decimation: must be an integer in 1\.\.50/);
});

test('static files: no escape from the web root', async () => {
  assert.equal((await fetch(`${base}index.html`)).status, 200);
  assert.equal((await fetch(`${base}vendor/three/build/three.module.js`)).status, 200);
  assert.equal((await fetch(`${base}..%2f..%2fetc/passwd`)).status, 404);
  assert.equal((await fetch(`${base}no-such-file.js`)).status, 404);
});

test('the page shows a gRPC error: replay of an unknown session', async () => {
  const browser = await launchBrowser();
  try {
    const page = await browser.newPage();
    await page.goto(`${base}?mode=replay&session=424242`);
    const errors = await until('an error shown', async () => {
      const e = await page.evaluate(() => democapViewer.errors());
      return e.length && e;
    });
    assert.match(errors[0], /session 424242: HTTP 404: id: NOT_FOUND/);
    assert.ok(await page.locator('#errors').isVisible());
  } finally {
    await browser.close();
  }
});

test('live view of an ended session says so; of an unknown one shows the gRPC error', async () => {
  const id = await newSession(serverPort);
  await endSession(serverPort, id);
  const browser = await launchBrowser();
  try {
    const page = await browser.newPage();
    await page.goto(`${base}?mode=live&session=${id}`);
    const banner = await until('the not-live banner', async () => {
      const b = await page.evaluate(() => democapViewer.banner());
      return b.includes('not live') && b;
    });
    assert.equal(banner, `Session ${id} is not live (ended); its record is in Replay.`);
    await page.goto(`${base}?mode=live&session=424242`);
    const errors = await until('an error shown', async () => {
      const e = await page.evaluate(() => democapViewer.errors());
      return e.length && e;
    });
    assert.match(errors[0], /capture server: NOT_FOUND: session 424242 does not exist/);
  } finally {
    await browser.close();
  }
});
