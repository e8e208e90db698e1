// Classic (non-module) script run while the page is parsed: start the page's API reads at once,
// so they overlap the parsing of plotly.js instead of waiting for the ES modules. It is also the
// one definition of what the ES modules share with it (api.js exports window.shimcastPages as ``shared``):
// the sessionStorage key of the API key, the page's serial and axis, and the paths of the reads.
(function () {
  var parts = location.pathname.split("/");
  var HEADS_PAGE_SIZE = 5000;
  var pages = {
    keyStorage: "shimcast.apiKey",
    headsPageSize: HEADS_PAGE_SIZE,
    /** The serial and axis of this page's address (/heads/{serial}/axes/{axis}), decoded. */
    serial: decodeURIComponent(parts[2] || ""),
    axis: decodeURIComponent(parts[4] || ""),
    headsPath: function (offset) {
      return "/api/v1/heads?limit=" + HEADS_PAGE_SIZE + "&offset=" + offset;
    },
    headPath: function (serial) {
      return "/api/v1/heads/" + encodeURIComponent(serial);
    },
    axisPath: function (serial, axis) {
      return pages.headPath(serial) + "/axes/" + encodeURIComponent(axis);
    },
    /** The axis page's first reads, by name. */
    axisReads: function (base) {
      return { axis: base, history: base + "/history", shim: base + "/shim", positioning: base + "/positioning?limit=20" };
    },
  };
  window.shimcastPages = pages;

  var page = document.currentScript.dataset.page;
  var paths = [];
  if (page === "fleet") paths = [pages.headsPath(0)];
  if (page === "head" && pages.serial) paths = [pages.headPath(pages.serial)];
  if (page === "axis" && pages.serial && pages.axis) {
    var reads = pages.axisReads(pages.axisPath(pages.serial, pages.axis));
    paths = [reads.axis, reads.history, reads.shim, reads.positioning];
  }
  var headers = { Accept: "application/json" };
  var key = sessionStorage.getItem(pages.keyStorage);
  if (key) headers.Authorization = "Bearer " + key;
  window.shimcastPrefetch = {};
  paths.forEach(function (path) {
    window.shimcastPrefetch[path] = fetch(path, { headers: headers });
  });
})();
