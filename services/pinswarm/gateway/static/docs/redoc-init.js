// Starts ReDoc on /redoc from the gateway's own files (no inline script, no CDN fonts).
(() => {
  'use strict';
  const el = document.getElementById('redoc');
  Redoc.init(el.dataset.specUrl, { hideDownloadButton: false, theme: { typography: { fontFamily: '"DejaVu Sans", sans-serif', headings: { fontFamily: '"DejaVu Sans", sans-serif' } } } }, el);
})();
