// Swagger UI on /docs, drawn from the copy served by the app (frontend/static/vendor/swagger-ui):
// a lab network reaches no CDN. A classic script (not a module): SwaggerUIBundle is a global.
(function () {
  const box = document.getElementById("swagger-ui");
  window.ui = window.SwaggerUIBundle({
    url: box.dataset.openapiUrl,
    dom_id: "#swagger-ui",
    layout: "BaseLayout",
    deepLinking: true,
    showExtensions: true,
    validatorUrl: null, // the default sends the spec to validator.swagger.io for a badge
    presets: [window.SwaggerUIBundle.presets.apis],
  });
})();
