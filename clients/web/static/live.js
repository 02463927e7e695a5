// Live mode: one WebSocket to the bridge (/api/live), reopened when it drops;
// the bridge itself reconnects to the capture server and says so. States are
// shown about 40 ms behind the newest one, interpolated between the two
// received states that bracket the display time (positions linearly,
// orientations by slerp, robot joints linearly), so motion is smooth at any
// display rate.
import * as THREE from 'three';
import { subprotocols } from './auth.js';

const DISPLAY_DELAY_MS = 40;
const BUFFER = 16;

function lerpArr(a, b, t) {
  return a.map((v, i) => v + (b[i] - v) * t);
}

function slerpQ(a, b, t) {
  const qa = new THREE.Quaternion(a[1], a[2], a[3], a[0]);
  const qb = new THREE.Quaternion(b[1], b[2], b[3], b[0]);
  qa.slerp(qb, t);
  return [qa.w, qa.x, qa.y, qa.z];
}

// The state between frames a and b at fraction t; discrete things (grasps,
// contacts, arrows, events) are a's.
export function interpolate(a, b, t) {
  if (!b || t <= 0) return a;
  const bParts = new Map(b.parts.map((p) => [p.name, p]));
  const parts = a.parts.map((p) => {
    const q = bParts.get(p.name);
    return q ? { ...p, p: lerpArr(p.p, q.p, t), q: slerpQ(p.q, q.q, t) } : p;
  });
  const bHands = new Map(b.hands.map((h) => [h.side, h]));
  const hands = a.hands.map((h) => {
    const g = bHands.get(h.side);
    return g && g.joints.length === h.joints.length
      ? { ...h, palm: lerpArr(h.palm, g.palm, t), joints: lerpArr(h.joints, g.joints, t) }
      : h;
  });
  // Robots: joint values linearly (the program's own interpolation between samples).
  const bRobots = new Map((b.robots || []).map((r) => [r.robot, r]));
  const robots = (a.robots || []).map((r) => {
    const s = bRobots.get(r.robot);
    return s && s.q.length === r.q.length ? { ...r, q: lerpArr(r.q, s.q, t) } : r;
  });
  return { ...a, parts, hands, robots };
}

export class LiveClient {
  // handlers: onAssembly(asm), onSession(s), onEvents(list), onStatus(), onError(text)
  constructor(session, handlers, decimation) {
    this.session = session || 'latest';
    this.decimation = decimation || 1;
    this.h = handlers;
    this.buffer = [];  // {frame, arrival_ms}
    this.bridgeUp = false;
    this.serverUp = null;
    this.serverError = '';
    this.state = 'connecting';
    this.counters = { tick: null, rate: 0, latency_ms: null, dropped: 0, bridge_dropped: 0, lateness_ms: 0 };
    this.arrivals = [];
    this.latencies = [];
    this.offsets = [];
    this.closed = false;
    this.retryMs = 250;
    this.open();
  }

  open() {
    if (this.closed) return;
    const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
    const url = `${proto}//${location.host}/api/live?session=${encodeURIComponent(this.session)}&decimation=${this.decimation}`;
    const ws = new WebSocket(url, subprotocols());
    this.ws = ws;
    ws.onopen = () => {
      this.bridgeUp = true;
      this.retryMs = 250;
      this.h.onStatus();
    };
    ws.onmessage = (e) => this.onMessage(JSON.parse(e.data));
    ws.onclose = () => {
      if (this.ws !== ws) return;
      const was = this.bridgeUp;
      this.bridgeUp = false;
      this.serverUp = null;
      if (was || this.state !== 'bridge-down') this.h.onStatus();
      this.state = 'bridge-down';
      if (!this.closed) {
        setTimeout(() => this.open(), this.retryMs);
        this.retryMs = Math.min(this.retryMs * 2, 2000);
      }
    };
  }

  close() {
    this.closed = true;
    if (this.ws) this.ws.close();
  }

  onMessage(m) {
    switch (m.type) {
      case 'server':
        this.serverUp = m.connected;
        this.serverError = m.error || '';
        this.captureServer = m.capture_server;
        if (!m.connected) this.state = 'server-down';
        this.h.onStatus();
        break;
      case 'waiting':
        this.state = 'waiting';
        this.h.onStatus();
        break;
      case 'assembly':
        this.h.onAssembly(m.assembly);
        break;
      case 'session':
        this.sessionInfo = m.session;
        this.state = 'live';
        this.buffer = [];
        this.offsets = [];
        this.h.onSession(m.session);
        this.h.onStatus();
        break;
      case 'update': this.onUpdate(m); break;
      case 'ended':
        this.state = 'ended';
        this.h.onStatus();
        break;
      case 'not_live':
        this.state = 'not-live';
        this.sessionInfo = m.session;
        this.h.onStatus();
        break;
      case 'error':
        this.h.onError(`capture server: ${m.error}`);
        break;
      default: break;
    }
  }

  onUpdate(m) {
    const now = performance.now();
    const f = m.frame;
    this.recommended = m.view || null;  // the server's eased recommended view (issue 14)
    this.buffer.push({ frame: f, arrival_ms: now });
    if (this.buffer.length > BUFFER) this.buffer.shift();
    // Clock offset between arrival and session time: the smallest over the
    // last 100 states (the one least delayed by the network and scheduling).
    this.offsets.push(now - f.time_us / 1000);
    if (this.offsets.length > 100) this.offsets.shift();
    this.offset = Math.min(...this.offsets);
    this.arrivals.push({ t: now, tick: f.tick });
    while (this.arrivals.length > 2 && now - this.arrivals[0].t > 2000) this.arrivals.shift();
    const first = this.arrivals[0], last = this.arrivals[this.arrivals.length - 1];
    const span = (last.t - first.t) / 1000;
    if (span > 0) this.counters.rate = (last.tick - first.tick) / span;
    if (f.wall_time_us) {
      this.latencies.push(Date.now() - f.wall_time_us / 1000);
      if (this.latencies.length > 50) this.latencies.shift();
      this.counters.latency_ms = this.latencies.reduce((a, b) => a + b, 0) / this.latencies.length;
    }
    this.counters.tick = f.tick;
    this.counters.dropped = m.dropped_total;
    this.counters.bridge_dropped = m.bridge_dropped;
    this.counters.lateness_ms = f.lateness_us / 1000;
    if (f.events && f.events.length) this.h.onEvents(f.events);
    if (m.status === 'ended') this.state = 'ended';
  }

  // The state to draw now, or null before the first one.
  current(nowMs) {
    const b = this.buffer;
    if (!b.length) return null;
    const t = nowMs - this.offset - DISPLAY_DELAY_MS;  // session time in ms
    let i = b.length - 1;
    while (i > 0 && b[i].frame.time_us / 1000 > t) --i;
    const a = b[i].frame, next = b[i + 1] && b[i + 1].frame;
    if (!next) return { frame: a, shownTick: a.tick };
    const ta = a.time_us / 1000, tb = next.time_us / 1000;
    const frac = Math.min(1, Math.max(0, (t - ta) / Math.max(tb - ta, 1e-3)));
    return { frame: interpolate(a, next, frac), shownTick: a.tick };
  }
}
