// JSON requests to the bridge. A failed request throws an Error whose message
// is the bridge's (it names the parameter, or the capture server's status).
export async function getJson(url) {
  let res;
  try {
    res = await fetch(url, { cache: 'no-store' });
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
  if (!res.ok) throw new Error(`HTTP ${res.status}: ${body.error || text}`);
  return body;
}
