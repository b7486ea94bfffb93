// Server-Sent Events over fetch: the bearer token travels in the Authorization header, never in the URL
// (EventSource cannot send headers, so a token would have to go in the query string, and so in logs).
(() => {
  'use strict';
  const PS = (window.PS = window.PS || {});

  // Parse the text/event-stream blocks of `buf`; returns the unparsed rest.
  function parseBlocks(buf, onEvent) {
    let i;
    while ((i = buf.indexOf('\n\n')) >= 0) {
      const block = buf.slice(0, i);
      buf = buf.slice(i + 2);
      let event = 'message';
      const data = [];
      for (const line of block.split('\n')) {
        if (!line || line[0] === ':') continue;
        const c = line.indexOf(':');
        const field = c < 0 ? line : line.slice(0, c);
        let value = c < 0 ? '' : line.slice(c + 1);
        if (value[0] === ' ') value = value.slice(1);
        if (field === 'event') event = value;
        else if (field === 'data') data.push(value);
      }
      if (data.length) onEvent(event, data.join('\n'));
    }
    return buf;
  }

  // openStream(url, token, {event(name, data), closed(error|null)}) -> {close()}
  PS.openStream = function openStream(url, token, on) {
    const ctrl = new AbortController();
    const headers = { accept: 'text/event-stream' };
    if (token) headers.authorization = 'Bearer ' + token;
    (async () => {
      let error = null;
      try {
        const r = await fetch(url, { headers, signal: ctrl.signal, cache: 'no-store' });
        if (!r.ok || !r.body) throw Object.assign(new Error('stream: HTTP ' + r.status), { status: r.status });
        const reader = r.body.getReader();
        const dec = new TextDecoder();
        let buf = '';
        for (;;) {
          const { value, done } = await reader.read();
          if (done) break;
          buf = parseBlocks(buf + dec.decode(value, { stream: true }).replace(/\r\n?/g, '\n'), on.event);
        }
      } catch (e) {
        error = e;
      }
      if (!ctrl.signal.aborted) on.closed(error);
    })();
    return { close: () => ctrl.abort() };
  };
})();
