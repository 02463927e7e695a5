// Helpers of the web viewer tests: real processes (democap-server on a temp
// SQLite file, `democap view --web`, `democap record`) on free loopback
// ports, Debian's chromium driven headless by playwright-core, and a reader
// of stored frames that goes straight to gRPC (web_probe), not through the
// bridge under test. Paths come from ctest's environment (tests/web/CMakeLists.txt).
import { spawn, execFile } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { promisify } from 'node:util';

const env = (name) => {
  const v = process.env[name];
  if (!v) throw new Error(`${name} is not set (run through ctest)`);
  return v;
};
export const BIN = env('DEMOCAP_BINARY_DIR');
export const SRC = env('DEMOCAP_SOURCE_DIR');
const NODE_MODULES = env('DEMOCAP_NODE_MODULES');
const CHROMIUM = process.env.DEMOCAP_CHROMIUM || '/usr/bin/chromium';
const FIREFOX = process.env.DEMOCAP_FIREFOX || '/usr/bin/firefox-esr';
export const DEMOCAP = path.join(BIN, 'clients/cli/democap');
const SERVER = path.join(BIN, 'server/rpc/democap-server');
const PROBE = path.join(BIN, 'tests/web/web_probe');

export function tempDir(tag) {
  return fs.mkdtempSync(path.join(os.tmpdir(), `democap-web-${tag}-`));
}

export function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.once('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// Polls fn() until it returns a truthy value; throws `what` after timeoutMs.
export async function until(what, fn, timeoutMs = 15000, everyMs = 50) {
  const end = Date.now() + timeoutMs;
  let last;
  for (;;) {
    try {
      last = await fn();
      if (last) return last;
    } catch (e) {
      last = e;
    }
    if (Date.now() > end) throw new Error(`timed out after ${timeoutMs} ms waiting for ${what} (last: ${last})`);
    await sleep(everyMs);
  }
}

function portOpen(port) {
  return new Promise((resolve) => {
    const s = net.connect(port, '127.0.0.1');
    s.once('connect', () => { s.destroy(); resolve(true); });
    s.once('error', () => resolve(false));
  });
}

// A child process whose output is kept; stop() kills exactly this process.
class Proc {
  constructor(file, args, name) {
    this.name = name;
    this.out = '';
    this.child = spawn(file, args, { stdio: ['ignore', 'pipe', 'pipe'] });
    this.child.stdout.on('data', (d) => { this.out += d; });
    this.child.stderr.on('data', (d) => { this.out += d; });
    this.exited = new Promise((resolve) => this.child.once('exit', (code, sig) => resolve({ code, sig })));
  }
  async stop(signal = 'SIGTERM') {
    if (this.child.exitCode === null && this.child.signalCode === null) this.child.kill(signal);
    return this.exited;
  }
}

// `extra`: more flags (e.g. --tls-cert, --tokens for tls.test.mjs).
export async function startServer(dir, port, extra = []) {
  const p = new Proc(SERVER, ['--listen', `127.0.0.1:${port}`, '--db', path.join(dir, 'democap.db'),
    '--catalog', path.join(SRC, 'server/catalog'), '--workcells', path.join(SRC, 'server/workcells'),
    '--log-level', 'warn', ...extra], 'democap-server');
  await until(`democap-server on port ${port}`, () => portOpen(port), 15000);
  return p;
}

export async function startBridge(serverPort, webPort, extra = []) {
  const p = new Proc(DEMOCAP, ['view', '--web', `127.0.0.1:${webPort}`, '--server', `127.0.0.1:${serverPort}`,
    ...extra], 'democap view --web');
  // One that exits (e.g. no assets: democap_web_assets not built) says why
  // at once instead of a 15 s time-out.
  const exited = p.exited.then(({ code }) => {
    throw new Error(`democap view --web exited ${code}: ${p.out}`);
  });
  exited.catch(() => {});
  await Promise.race([until('the web viewer bridge', () => p.out.includes('web viewer at'), 15000), exited]);
  return p;
}

// `democap record` of the synthetic airplane; `done` resolves to the session
// id. The demonstrator may give up a step on a loaded machine (exit 1, the
// session still ended and its id printed): that is logged, not an error here;
// each test asserts on the events it needs.
export function record(serverPort, extra = []) {
  const p = new Proc(DEMOCAP, ['record', '--assembly', 'airplane', '--source', 'synthetic:airplane',
    '--server', `127.0.0.1:${serverPort}`, ...extra], 'democap record');
  p.done = p.exited.then(({ code }) => {
    p.code = code;
    const lines = p.out.trim().split('\n');
    const id = lines[lines.length - 1].trim();
    if (!/^[0-9]+$/.test(id)) throw new Error(`democap record exited ${code} without a session: ${p.out}`);
    if (code !== 0) console.log(`note: democap record exited ${code}: ${p.out}`);
    return id;
  });
  return p;
}

const execFileP = promisify(execFile);

// `democap session new`: a live session of the airplane; resolves to its id.
export async function newSession(serverPort) {
  const { stdout } = await execFileP(DEMOCAP, ['session', 'new', '--assembly', 'airplane', '--server',
    `127.0.0.1:${serverPort}`]);
  return stdout.trim();
}

export async function endSession(serverPort, id) {
  await execFileP(DEMOCAP, ['session', 'end', id, '--server', `127.0.0.1:${serverPort}`]);
}

// Both hands pick a part each and hold them up (tests/web/two_hand_pick.cc).
export function twoHandPick(serverPort, id) {
  const p = new Proc(path.join(BIN, 'tests/web/two_hand_pick'), [`127.0.0.1:${serverPort}`, id], 'two_hand_pick');
  p.done = p.exited.then(({ code }) => {
    if (code !== 0) throw new Error(`two_hand_pick exited ${code}: ${p.out}`);
  });
  return p;
}

// tests/web/robot_run_fixture.cc: `write DB FOLDER TICKS` -> session id;
// `fk FOLDER ROBOT q...` -> {links: [{name, T}]}.
export async function robotFixture(...args) {
  const { stdout } = await execFileP(path.join(BIN, 'tests/web/robot_run_fixture'), args.map(String),
    { maxBuffer: 16 << 20 });
  return stdout.trim();
}

export async function probe(serverPort, ...args) {
  const { stdout } = await execFileP(PROBE, [`127.0.0.1:${serverPort}`, ...args], { maxBuffer: 256 << 20 });
  return stdout.trim().split('\n').filter(Boolean).map((l) => JSON.parse(l));
}

export async function launchBrowser(extraArgs = []) {
  const require = createRequire(path.join(NODE_MODULES, 'noop.js'));
  const { chromium } = require('playwright-core');
  return chromium.launch({
    executablePath: CHROMIUM,
    headless: true,
    // Root in CI has no user namespace sandbox; WebGL through SwiftShader.
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', ...extraArgs],
  });
}

// A command of the server binary or the CLI; resolves to its stdout.
export async function run(which, args) {
  const { stdout } = await execFileP(which === 'server' ? SERVER : DEMOCAP, args, { maxBuffer: 16 << 20 });
  return stdout;
}

// Debian's firefox-esr through WebDriver BiDi (puppeteer-core; playwright-core
// needs its own patched Firefox) in a windowed session on its own Xvfb
// display: headless Firefox gets no WebGL without a GPU. close() ends both.
export async function launchFirefox() {
  const xvfb = spawn('Xvfb', ['-displayfd', '3', '-screen', '0', '1400x900x24', '-nolisten', 'tcp'],
    { stdio: ['ignore', 'ignore', 'pipe', 'pipe'] });
  const display = await new Promise((resolve, reject) => {
    let text = '';
    xvfb.stdio[3].on('data', (d) => {
      text += d;
      if (text.includes('\n')) resolve(`:${text.trim()}`);
    });
    xvfb.once('exit', (code) => reject(new Error(`Xvfb exited ${code}`)));
  });
  const require = createRequire(path.join(NODE_MODULES, 'noop.js'));
  const puppeteer = require('puppeteer-core');
  let browser;
  try {
    browser = await puppeteer.launch({ browser: 'firefox', executablePath: FIREFOX, headless: false,
      env: { ...process.env, DISPLAY: display } });
  } catch (e) {
    xvfb.kill('SIGKILL');
    throw e;
  }
  return {
    browser,
    display,
    async close() {
      await browser.close().catch(() => {});
      xvfb.kill('SIGTERM');
    },
  };
}

// Capture framework §II-D: c' = c + 128 if c <= 127 else c - 128, per channel.
export const arrowColor = (rgb) => rgb.map((c) => (c <= 127 ? c + 128 : c - 128));

// Pixels of a PNG (decoded by the browser) whose colour is a shade of each of
// `colors`: same direction in RGB within `maxAngle` rad, brighter than 40.
export async function countShades(browser, png, colors, maxAngle = 0.06) {
  const page = await browser.newPage();
  try {
    return await page.evaluate(async ({ b64, colors, maxAngle }) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const c = document.createElement('canvas');
      c.width = img.width;
      c.height = img.height;
      const ctx = c.getContext('2d');
      ctx.drawImage(img, 0, 0);
      const d = ctx.getImageData(0, 0, c.width, c.height).data;
      const units = colors.map((k) => { const n = Math.hypot(...k); return k.map((v) => v / n); });
      const counts = colors.map(() => 0);
      const cosMax = Math.cos(maxAngle);
      for (let i = 0; i < d.length; i += 4) {
        const r = d[i], g = d[i + 1], b = d[i + 2];
        if (Math.max(r, g, b) <= 40) continue;
        const n = Math.hypot(r, g, b);
        units.forEach((u, j) => { if ((r * u[0] + g * u[1] + b * u[2]) / n >= cosMax) counts[j]++; });
      }
      return counts;
    }, { b64: png.toString('base64'), colors, maxAngle });
  } finally {
    await page.close();
  }
}
