// JSON requests to the bridge. A failed request throws an Error whose message
// is the bridge's (it names the parameter, or the capture server's status);
// a refused token (401, 403) throws an AuthError (auth.js).
import { AuthError, authHeaders } from './auth.js';

export async function getJson(url) {
  let res;
  try {
    res = await fetch(url, { cache: 'no-store', headers: authHeaders() });
  } catch (e) {
    throw new Error(`viewer bridge unreachable (${e.message})`);
  }
  const text = await res.text();
  let body;
  try {
    body = JSON.parse(text);
  } catch {
    body = { error: text };
  }
  if (res.status === 401 || res.status === 403) throw new AuthError(res.status, `HTTP ${res.status}: ${body.error || text}`);
  if (!res.ok) throw new Error(`HTTP ${res.status}: ${body.error || text}`);
  return body;
}
