// Starts Swagger UI on /docs from the gateway's own files (no inline script, no CDN, no validator badge).
(() => {
  'use strict';
  const el = document.getElementById('swagger-ui');
  window.ui = SwaggerUIBundle({
    url: el.dataset.specUrl,
    dom_id: '#swagger-ui',
    layout: 'BaseLayout',
    deepLinking: true,
    showExtensions: true,
    showCommonExtensions: true,
    validatorUrl: null,
    presets: [SwaggerUIBundle.presets.apis],
  });
})();
