(function () {
  "use strict";
  // The run's figure is JSON in the page; plotly.js (inline above) draws and animates it.
  const page = JSON.parse(document.getElementById("coopgvf-data").textContent);
  const fig = page.figure;
  const div = document.getElementById("view");
  let playing = false;
  // plotly.js rejects the promise of an animation that a later one interrupts (pause does),
  // with no reason: that is how it stops, not an error
  window.addEventListener("unhandledrejection", function (e) {
    if (e.reason === undefined) e.preventDefault();
  });
  const still = { mode: "immediate", frame: { duration: 0, redraw: true },
                  transition: { duration: 0 } };
  Plotly.newPlot(div, fig.data, fig.layout, fig.config)
    .then(function () { return Plotly.addFrames(div, fig.frames); })
    .then(function () {
      div.on("plotly_animated", function () { playing = false; });
      div.on("plotly_animatingframe", function () { playing = true; });
      document.addEventListener("keydown", function (e) {
        if (e.code !== "Space" || e.target.tagName === "INPUT") return;
        e.preventDefault();
        const menu = fig.layout.updatemenus[0].buttons;
        if (playing) { playing = false; Plotly.animate(div, [null], still); }
        else { Plotly.animate(div, null, menu[0].args[1]); }
      });
      document.body.dataset.agentsDrawn = String(page.agents_drawn.length);
      window.coopgvfReady = true;
    });
})();
