// Plotly look and colours. The colours are read from the CSS custom properties that base.html
// renders from ddfs/pages/theme.py, so a meaning has one colour on every page and in every plot.

const css = getComputedStyle(document.documentElement);
export function colour(meaning) {
  return css.getPropertyValue(`--c-${meaning.replace(/_/g, "-")}`).trim() || "#444";
}
export const MODEL_MEANING = { paper: "model", two_dof: "model2" };

export function whenPlotly() {
  if (window.Plotly) return Promise.resolve(window.Plotly);
  return new Promise((resolve, reject) => {
    const started = performance.now();
    const tick = () => {
      if (window.Plotly) resolve(window.Plotly);
      else if (performance.now() - started > 15000) reject(new Error("Plotly.js did not load from /vendor/plotly.min.js"));
      else setTimeout(tick, 20);
    };
    tick();
  });
}

const axisStyle = { gridcolor: "#eceff3", zerolinecolor: "#d5dae1", linecolor: "#9aa3af", ticks: "outside", tickcolor: "#9aa3af", automargin: true };

/** Text from a file (channel names, units) made literal for Plotly, which reads a little HTML
 * (<br>, <b>, entities) in titles, trace names and hover templates. */
export function plotText(text) {
  return String(text).replace(/&/g, "&amp;").replace(/</g, "&lt;").replace(/>/g, "&gt;");
}

/** Axis title with its unit, e.g. axisTitle("force", "N") -> "force (N)"; "–" for dimensionless. */
export function axisTitle(name, unit) { return `${plotText(name)} (${plotText(unit || "–")})`; }

export function layout(extra = {}) {
  return {
    font: { family: "system-ui, -apple-system, Segoe UI, Roboto, sans-serif", size: 12, color: "#1f2937" },
    paper_bgcolor: "#ffffff", plot_bgcolor: "#ffffff",
    margin: { l: 70, r: 20, t: 30, b: 50 },
    hovermode: "closest",
    // above the plot, growing upwards (the top margin expands): a legend of two rows is never
    // drawn over the traces
    legend: { orientation: "h", x: 0, y: 1.02, yanchor: "bottom" },
    xaxis: { ...axisStyle }, yaxis: { ...axisStyle },
    ...extra,
  };
}
export function axis(title, extra = {}) { return { ...axisStyle, title: { text: title }, ...extra }; }

/** Plotly config: PNG export is Plotly's camera button; an SVG button sits next to it. */
export function config(filename = "ddfs-plot") {
  return {
    responsive: true, displaylogo: false,
    toImageButtonOptions: { format: "png", filename, scale: 2 },
    modeBarButtonsToAdd: [{
      name: "Download plot as SVG",
      icon: { width: 1000, height: 1000, path: "M500 50 L850 400 H620 V750 H380 V400 H150 Z M150 850 H850 V950 H150 Z", transform: "matrix(1 0 0 -1 0 1000)" },
      click: (gd) => window.Plotly.downloadImage(gd, { format: "svg", filename }),
    }],
  };
}
