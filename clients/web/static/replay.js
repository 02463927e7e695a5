// Replay mode: a stored session read back through the bridge in chunks of
// ticks (GET /api/frames), cached, and shown tick by tick exactly as stored:
// no interpolation, so the scene graph holds the stored poses.
import { getJson } from './api.js';

const CHUNK = 500;
const TICK_MS = 20;

export class Replay {
  // handlers: onAssembly(asm), onSession(session) (awaited before the first
  // frame is shown), onFrame(frame), onEvents(list), onError(text)
  constructor(sessionId, handlers) {
    this.id = sessionId;
    this.h = handlers;
    this.chunks = new Map();  // chunk index -> Promise<Map<tick, frame>>
    this.tick = 0;
    this.playing = false;
    this.speed = 1;
    this.timeMs = 0;
    this.pending = null;
  }

  async load(startTick) {
    this.session = await getJson(`/api/session?id=${encodeURIComponent(this.id)}`);
    this.lastTick = Math.max(0, Number(this.session.frame_count) - 1);
    const asm = this.session.assembly
      ? await getJson(`/api/assembly?name=${encodeURIComponent(this.session.assembly)}`)
      : { name: '', classes: [], instances: [] };
    this.h.onAssembly(asm);
    if (this.h.onSession) await this.h.onSession(this.session);
    const ev = await getJson(`/api/events?session=${encodeURIComponent(this.id)}`);
    this.events = (ev.events || []).map((e) => ({ ...e, tick: Number(e.tick) }));
    this.h.onEvents(this.events);
    // A seek asked for while loading (the user scrubbed) wins over the start tick.
    if (this.want === undefined) await this.seek(startTick || 0);
    this.loaded = true;
  }

  chunk(k) {
    if (!this.chunks.has(k)) {
      const from = k * CHUNK, to = from + CHUNK - 1;
      const p = getJson(`/api/frames?session=${encodeURIComponent(this.id)}&from=${from}&to=${to}`)
        .then((r) => new Map(r.frames.map((f) => [f.tick, f])));
      p.catch(() => this.chunks.delete(k));
      this.chunks.set(k, p);
    }
    return this.chunks.get(k);
  }

  // Shows tick n (clamped to the session); resolves once it is in the scene.
  async seek(n) {
    n = Math.max(0, Math.min(this.lastTick, Math.round(n)));
    this.want = n;
    const k = Math.floor(n / CHUNK);
    const frames = await this.chunk(k);
    if (this.want !== n) return this.tick;  // a later seek won
    if (n % CHUNK > CHUNK * 0.8 && (k + 1) * CHUNK <= this.lastTick) this.chunk(k + 1);
    const f = frames.get(n);
    this.tick = n;
    this.timeMs = n * TICK_MS;
    if (f) this.h.onFrame(f);
    else this.h.onError(`tick ${n} is not stored`);
    return n;
  }

  step(d) {
    this.playing = false;
    return this.seek(this.tick + d);
  }

  // Advances playback by dt seconds of display time.
  update(dt) {
    if (!this.playing || this.pending) return;
    this.timeMs += dt * 1000 * this.speed;
    let n = Math.floor(this.timeMs / TICK_MS);
    if (n >= this.lastTick) {
      n = this.lastTick;
      this.playing = false;
    }
    if (n === this.tick) return;
    const t = this.timeMs;
    this.pending = this.seek(n).finally(() => {
      this.pending = null;
      this.timeMs = Math.max(this.timeMs, t);
    });
  }
}
