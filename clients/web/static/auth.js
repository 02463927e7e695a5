// The page's token for a bridge started with --web-tokens (docs/web-viewer.md
// "Tokens"). Kept in sessionStorage: it lasts as long as the tab, is not
// shared with other tabs or written to disk like localStorage, and, unlike a
// cookie, the browser never sends it by itself (no cross-site request or
// WebSocket can use it). Sent as `Authorization: Bearer` on fetch and as the
// WebSocket subprotocol `democap.bearer.TOKEN` (a browser cannot set headers
// on a WebSocket; a token in the URL would end up in history and logs).
const KEY = 'democap.token';

export function token() {
  return sessionStorage.getItem(KEY) || '';
}

export function setToken(t) {
  if (t) sessionStorage.setItem(KEY, t.trim());
  else sessionStorage.removeItem(KEY);
}

export function authHeaders() {
  const t = token();
  return t ? { Authorization: `Bearer ${t}` } : {};
}

// Subprotocols for new WebSocket(url, ...): democap.v1 always (the bridge
// answers with it), the token beside it when there is one.
export function subprotocols() {
  const t = token();
  return t ? ['democap.v1', `democap.bearer.${t}`] : ['democap.v1'];
}

// An error of a refused token (HTTP 401/403 from the bridge).
export class AuthError extends Error {
  constructor(status, message) {
    super(message);
    this.status = status;
  }
}
