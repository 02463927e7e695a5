// The web viewer over HTTPS and WSS with tokens (issue 15 items 1-2): a
// democap-server with TLS and a tokens file, a bridge (`democap view --web`)
// that reaches it with the CLI's --tls-ca and a viewer token and serves the
// page with --web-cert/--web-key/--web-tokens. Certificates come from
// deploy/make-lab-ca.sh at run time (no key is committed). Chromium does not
// trust the lab CA (it has its own certificate store), so it is started with
// --ignore-certificate-errors; Node's requests below do check the chain
// against the lab CA.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import https from 'node:https';
import path from 'node:path';
import { SRC, freePort, launchBrowser, run, startBridge, startServer, tempDir, until } from './harness.mjs';

let dir, tls, server, bridge, browser, base, serverPort, session, file;
const tokens = {};
const client = () => ['--server', `127.0.0.1:${serverPort}`, '--tls-ca', path.join(tls, 'ca.pem')];

before(async () => {
  dir = tempDir('tls');
  tls = path.join(dir, 'tls');
  execFileSync('bash', [path.join(SRC, 'deploy/make-lab-ca.sh'), tls], { stdio: 'ignore' });
  file = path.join(dir, 'tokens');
  for (const [name, role] of [['view', 'viewer'], ['trk', 'tracker'], ['op', 'operator'], ['adm', 'admin'],
    ['gone', 'viewer']])
    tokens[name] = (await run('server', ['token', 'add', name, '--role', role, '--tokens', file])).trim();
  serverPort = await freePort();
  server = await startServer(dir, serverPort, ['--tls-cert', path.join(tls, 'server.pem'),
    '--tls-key', path.join(tls, 'server.key'), '--tokens', file]);
  bridge = await startBridge(serverPort, await freePort(), ['--tls-ca', path.join(tls, 'ca.pem'),
    '--token', tokens.view, '--web-cert', path.join(tls, 'server.pem'), '--web-key', path.join(tls, 'server.key'),
    '--web-tokens', file]);
  base = bridge.out.match(/web viewer at (https:\/\/\S+\/)/)[1];
  browser = await launchBrowser(['--ignore-certificate-errors']);
});

after(async () => {
  if (browser) await browser.close();
  for (const p of [bridge, server]) if (p) await p.stop('SIGKILL');
  fs.rmSync(dir, { recursive: true, force: true });
});

// GET over HTTPS trusting only the lab CA; `headers` as given.
function get(url, headers = {}) {
  return new Promise((resolve, reject) => {
    const req = https.get(base + url, { ca: fs.readFileSync(path.join(tls, 'ca.pem')), headers }, (res) => {
      let text = '';
      res.on('data', (d) => { text += d; });
      res.on('end', () => resolve({ status: res.statusCode, headers: res.headers, body: text ? JSON.parse(text) : null }));
    });
    req.on('error', reject);
  });
}

const upgrade = (protocols) => ({ Connection: 'Upgrade', Upgrade: 'websocket', 'Sec-WebSocket-Version': '13',
  'Sec-WebSocket-Key': 'dGhlIHNhbXBsZSBub25jZQ==', ...(protocols ? { 'Sec-WebSocket-Protocol': protocols } : {}) });

test('the API and the WebSocket refuse a missing, wrong or tracker token and name the cause', async () => {
  let r = await get('api/sessions');
  assert.equal(r.status, 401);
  assert.equal(r.body.param, 'token');
  assert.match(r.body.error, /token: none presented.*role viewer/);
  assert.match(r.headers['www-authenticate'], /^Bearer/);
  r = await get('api/sessions', { Authorization: `Bearer ${tokens.view.replace(/.$/, (c) => (c === '0' ? '1' : '0'))}` });
  assert.equal(r.status, 401);
  assert.match(r.body.error, /'view' is unknown or its secret is wrong/);
  assert.ok(!r.body.error.includes(tokens.view.split('.')[1]), 'the secret is not echoed');
  r = await get('api/sessions', { Authorization: `Bearer ${tokens.trk}` });
  assert.equal(r.status, 403);
  assert.match(r.body.error, /needs role viewer.*'trk' is tracker/);
  r = await get('api/live', upgrade('democap.v1'));
  assert.equal(r.status, 401);
  assert.match(r.body.error, /none presented/);
  r = await get('api/live', upgrade(`democap.v1, democap.bearer.${tokens.trk}`));
  assert.equal(r.status, 403);
  r = await get('api/sessions', { Authorization: `Bearer ${tokens.view}` });
  assert.equal(r.status, 200);
  assert.deepEqual(r.body.sessions || [], []);
});

test('off loopback the bridge starts only with TLS and tokens', async () => {
  await assert.rejects(run('democap', ['view', '--web', '0.0.0.0:0', ...client(), '--token', tokens.view,
    '--web-cert', path.join(tls, 'server.pem'), '--web-key', path.join(tls, 'server.key')]),
  (e) => e.code === 2 && /not loopback: serving the viewer there needs TLS and tokens/.test(e.stderr));
  await assert.rejects(run('democap', ['view', '--web', '127.0.0.1:0', '--web-tokens', path.join(dir, 'tokens')]),
    (e) => e.code === 2 && /--web-tokens needs --web-cert/.test(e.stderr));
});

test('plain HTTP to the HTTPS port gets no page', async () => {
  const res = await fetch(base.replace('https:', 'http:')).then((x) => x.status, (e) => e.cause?.code || 'error');
  assert.notEqual(res, 200);
});

test('the page without a token asks for one and says why; with one it shows a live session over WSS', async () => {
  session = (await run('democap', ['session', 'new', '--assembly', 'airplane', ...client(), '--token', tokens.op])).trim();
  assert.match(session, /^[0-9]+$/);
  const context = await browser.newContext({ ignoreHTTPSErrors: true });
  const page = await context.newPage();
  await page.goto(`${base}?maxfps=10`);
  const login = await until('the token prompt', () => page.evaluate(() => {
    const l = window.democapViewer && window.democapViewer.login();
    return l && l.asked ? l : null;
  }));
  assert.match(login.reason, /This viewer needs a token: HTTP 401: token: none presented/);
  assert.equal(await page.evaluate(() => window.democapViewer.status()), null, 'no live mode started');
  assert.ok(await page.isVisible('#login'));

  await page.fill('#token', tokens.view);
  await Promise.all([page.waitForNavigation(), page.click('#login button')]);
  assert.equal(await page.evaluate(() => sessionStorage.getItem('democap.token')), tokens.view);
  const first = await until('the live session over WSS', () => page.evaluate((id) => {
    const s = window.democapViewer.status();
    const t = window.democapViewer.tick();
    return s && s.state === 'live' && s.session === id && t !== null && window.democapViewer.parts().length > 0
      ? t : null;
  }, session), 30000);
  const later = await until('ticks advancing', () => page.evaluate((t0) => {
    const t = window.democapViewer.tick();
    return t >= t0 + 25 ? t : null;
  }, first), 15000);
  assert.ok(later > first);
  assert.equal(await page.evaluate(() => location.protocol), 'https:');
  assert.equal(await page.evaluate(() => window.democapViewer.login().asked), false);
  await context.close();
  await run('democap', ['session', 'end', session, ...client(), '--token', tokens.op]);
});

test('the audit lists the operator\'s create and end only: nothing of the refused or read-only calls', async () => {
  const lines = (await run('democap', ['audit', '--json', ...client(), '--token', tokens.adm])).trim().split('\n');
  const rows = lines.filter(Boolean).map((l) => JSON.parse(l)).reverse();
  assert.deepEqual(rows.map((r) => [r.action, r.session_id, r.principal]), [['create', session, 'op'], ['end', session, 'op']]);
});

// SIGHUP makes the bridge read --web-tokens again (as democap-server does its
// --tokens): a token added to the file is accepted, a removed one refused even
// though it was verified (and cached) before; a broken file keeps the tokens
// in force. The server is not signalled: only the bridge's check changes.
test('SIGHUP reloads --web-tokens: an added token is accepted, a removed one refused', async () => {
  const auth = (token) => ({ Authorization: `Bearer ${token}` });
  assert.equal((await get('api/sessions', auth(tokens.gone))).status, 200);
  const fresh = (await run('server', ['token', 'add', 'fresh', '--role', 'viewer', '--tokens', file])).trim();
  assert.equal((await get('api/sessions', auth(fresh))).status, 401, 'not before the reload');
  const lines = fs.readFileSync(file, 'utf8').split('\n');
  assert.ok(lines.some((l) => l.startsWith('gone ')));
  fs.writeFileSync(file, lines.filter((l) => !l.startsWith('gone ')).join('\n'));
  const reloads = (bridge.out.match(/web tokens reloaded/g) || []).length;
  bridge.child.kill('SIGHUP');
  await until('the bridge\'s reload', () => (bridge.out.match(/web tokens reloaded: 5 from /g) || []).length > reloads);
  assert.equal((await get('api/sessions', auth(fresh))).status, 200);
  const r = await get('api/sessions', auth(tokens.gone));
  assert.equal(r.status, 401);
  assert.match(r.body.error, /'gone' is unknown or its secret is wrong/);
  assert.equal((await get('api/sessions', auth(tokens.view))).status, 200);

  const good = fs.readFileSync(file, 'utf8');
  fs.writeFileSync(file, good + 'broken line\n');
  bridge.child.kill('SIGHUP');
  await until('the refused reload', () => bridge.out.includes('web tokens not reloaded'));
  assert.match(bridge.out, /SIGHUP: web tokens not reloaded: .*tokens:[0-9]+: .*the old tokens stay/);
  assert.equal((await get('api/sessions', auth(fresh))).status, 200, 'the tokens in force stay');
  assert.equal(bridge.child.exitCode, null, 'SIGHUP does not stop the bridge');
  fs.writeFileSync(file, good);
});
