// Classic (non-module) script run while the page is parsed, before its stylesheet (a script
// after a stylesheet waits for it): start the page's API reads at once, so they overlap the
// loading of the modules instead of waiting for them; on the head and axis pages, start
// plotly.js too. The server writes its features (GET /dashboard/features.json) into the page
// as a JSON block, so the reads that depend on them start here as well. It is also the one
// definition of what the ES modules share with it (api.js exports window.shimcastPages as
// ``shared``): the sessionStorage key of the API key, the page's serial and axis, the features,
// and the paths of the reads.
(function () {
  var parts = location.pathname.split("/");
  var pages = {
    keyStorage: "shimcast.apiKey",
    featuresPath: "/dashboard/features.json",
    /** plotly.js: the partial bundle vendored in static/vendor (its version in the name, so the
     *  server lets it be cached for a year). */
    plotlyPath: "/static/vendor/plotly-basic-4.1.1.min.js",
    /** Heads a page of the fleet table, and the aggregates beside it (fleet.js). */
    fleetRows: 200,
    fleetSummaryPath: "/api/v1/fleet/summary?due_limit=40&horizon_days=365",
    /** The fleet list for a query object (its keys in order: the same object, the same path). */
    fleetListPath: function (query) {
      return "/api/v1/heads?" + new URLSearchParams(query).toString();
    },
    /** The serial and axis of this page's address (/heads/{serial}/axes/{axis}), decoded. */
    serial: decodeURIComponent(parts[2] || ""),
    axis: decodeURIComponent(parts[4] || ""),
    headPath: function (serial) {
      return "/api/v1/heads/" + encodeURIComponent(serial);
    },
    axisPath: function (serial, axis) {
      return pages.headPath(serial) + "/axes/" + encodeURIComponent(axis);
    },
    /** The axis page's first reads, by name. */
    axisReads: function (base) {
      return {
        axis: base, history: base + "/history", shim: base + "/shim", positioning: base + "/positioning?limit=20",
        readings: base + "/backlash?limit=" + pages.readingsShown,
      };
    },
    /** The latest readings the axis page lists. */
    readingsShown: 10,
    /** A list of jobs (jobs.js loadJobs), 100 unless the query says otherwise. */
    jobsPath: function (query) {
      return "/api/v1/jobs?" + new URLSearchParams(Object.assign({ limit: "100" }, query)).toString();
    },
    /** The axis page's jobs: the open ones and the last finished (axis.js refreshJobs). */
    axisJobQueries: function (serial, axis) {
      return [
        { serial: serial, axis: axis, status: "open" },
        { serial: serial, axis: axis, status: "done", limit: "10" },
        { serial: serial, axis: axis, status: "cancelled", limit: "5" },
      ];
    },
    /** The fleet chart's open jobs (fleet.js). */
    fleetJobsPath: "/api/v1/jobs?status=open&limit=1000",
    /** A head's (or one axis's) alerts (alerts.js loadAlerts). */
    alertsPath: function (query) {
      var params = new URLSearchParams({ serial: query.serial, limit: String(query.limit || 20) });
      if (query.axis) params.set("axis", query.axis);
      return "/api/v1/alerts?" + params.toString();
    },
    /** The connections that feed a head (sources.js refreshSources). */
    sourcesPath: function (serial) {
      return "/api/v1/sources?serial=" + encodeURIComponent(serial);
    },
    /** GET /dashboard/features.json's answer, as the server wrote it into the page (null when
     *  it did not: api.js features() then asks). */
    features: readFeatures(),
  };
  window.shimcastPages = pages;

  function readFeatures() {
    var block = document.getElementById("shimcast-features");
    try {
      return block ? JSON.parse(block.textContent) : null;
    } catch {
      return null;
    }
  }

  var page = document.currentScript.dataset.page;
  var available = pages.features || {};
  var paths = [];
  var after = []; // started once the first of ``paths`` is answered 200
  var reads, script;
  if (page === "fleet") {
    // fleet.js's first reads: the aggregates, and the first page in the default order when the
    // address holds no filters.
    paths = [pages.fleetSummaryPath];
    if (!location.search) paths.push(pages.fleetListPath({ sort: "due", limit: pages.fleetRows, offset: 0 }));
    if (available.jobs) paths.push(pages.fleetJobsPath); // the chart's
  }
  if (page === "head" && pages.serial) paths = [pages.headPath(pages.serial)];
  if (page === "axis" && pages.serial && pages.axis) {
    reads = pages.axisReads(pages.axisPath(pages.serial, pages.axis));
    paths = [reads.axis, reads.history, reads.shim, reads.positioning];
    // What the page waits for before it is drawn (axis.js main), when the features say so;
    // started once the axis is known to exist (a page for no such axis asks for none of them).
    if (available.jobs) {
      pages.axisJobQueries(pages.serial, pages.axis).forEach(function (query) {
        after.push(pages.jobsPath(query));
      });
    }
    if (available.alerts) after.push(pages.alertsPath({ serial: pages.serial, axis: pages.axis }));
    after.push(reads.readings, pages.sourcesPath(pages.serial));
  }
  // The head and axis pages, whose charts are their content, fetch plotly.js at once (the fleet
  // page asks for it once its table is painted: plot.js).
  if (page === "head" || page === "axis") {
    script = document.createElement("script");
    script.id = "plotly-js";
    script.src = pages.plotlyPath;
    script.async = true;
    document.head.appendChild(script);
  }
  // Every page asks which optional API parts exist (api.js features()) before its second reads,
  // unless the server wrote them into the page.
  if (!pages.features) paths.push(pages.featuresPath);
  var headers = { Accept: "application/json" };
  var key = sessionStorage.getItem(pages.keyStorage);
  if (key) headers.Authorization = "Bearer " + key;
  var early = {};
  window.shimcastPrefetch = early;
  paths.forEach(function (path) {
    early[path] = fetch(path, { headers: headers });
  });
  // A read that waits for the first: null (and gone from the map) when that was refused, so
  // api.js asks itself should the page want it after all.
  after.forEach(function (path) {
    early[path] = early[paths[0]].then(function (first) {
      if (first.ok) return fetch(path, { headers: headers });
      if (early[path]) delete early[path];
      return null;
    }, function () {
      delete early[path];
      return null;
    });
  });
})();
