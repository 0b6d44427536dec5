// deploydyn CZML harness: ?czml=FILE&mode=viewer|datasource
"use strict";
(async function () {
  const params = new URLSearchParams(window.location.search);
  const url = params.get("czml");
  const mode = params.get("mode") || "viewer";
  try {
    let viewer = null;
    if (mode === "viewer") {
      viewer = new Cesium.Viewer("view", {
        baseLayer: false, // no imagery provider at all: nothing is fetched
        terrainProvider: new Cesium.EllipsoidTerrainProvider(),
        baseLayerPicker: false, geocoder: false, homeButton: false, sceneModePicker: false,
        navigationHelpButton: false, fullscreenButton: false, infoBox: false,
        selectionIndicator: false, timeline: false, animation: false,
        skyBox: false, skyAtmosphere: false, requestRenderMode: true,
      });
      viewer.scene.globe.show = true;
    }
    const ds = await Cesium.CzmlDataSource.load(url);
    if (viewer) {
      await viewer.dataSources.add(ds);
      viewer.render();
    }
    window.__viewer = viewer;
    window.__ds = ds;
    window.__ready = true;
  } catch (e) {
    window.__error = String(e && e.stack ? e.stack : e);
  }
})();

function icrfToFixed(time) {
  // The matrix CesiumJS itself uses for INERTIAL positions (PositionProperty.convertToReferenceFrame).
  const T = Cesium.Transforms;
  let m = T.computeIcrfToFixedMatrix(time, new Cesium.Matrix3());
  const icrfLoaded = m !== undefined;
  if (!icrfLoaded) {
    m = T.computeTemeToPseudoFixedMatrix(time, new Cesium.Matrix3());
  }
  return { m: m, icrfLoaded: icrfLoaded };
}

// probes: [{id, iso}] -> per probe the entity's state as CesiumJS evaluates it at that time
window.probe = function (probes) {
  const viewer = window.__viewer;
  const ds = window.__ds;
  const out = [];
  for (const p of probes) {
    const time = Cesium.JulianDate.fromIso8601(p.iso);
    if (viewer) {
      viewer.clock.currentTime = time; // step the clock, then draw that frame
      viewer.scene.requestRender();
      viewer.render();
    }
    const e = ds.entities.getById(p.id);
    const posF = e.position.getValue(time);
    const posI = e.position.getValueInReferenceFrame(time, Cesium.ReferenceFrame.INERTIAL);
    const q = e.orientation.getValue(time);
    const mm = e.computeModelMatrix(time);
    const f = icrfToFixed(time);
    out.push({
      available: e.isAvailable(time),
      posF: posF ? [posF.x, posF.y, posF.z] : null,
      posI: posI ? [posI.x, posI.y, posI.z] : null,
      q: q ? [q.x, q.y, q.z, q.w] : null,
      // column-major arrays (CesiumJS's storage order)
      inertialToFixed: Cesium.Matrix3.toArray(f.m),
      icrfLoaded: f.icrfLoaded,
      model: mm ? Cesium.Matrix4.toArray(mm) : null,
      clockIso: viewer ? Cesium.JulianDate.toIso8601(viewer.clock.currentTime) : null,
    });
  }
  return out;
};

window.clockInfo = function () {
  const c = window.__viewer ? window.__viewer.clock : window.__ds.clock;
  return {
    start: Cesium.JulianDate.toIso8601(c.startTime),
    stop: Cesium.JulianDate.toIso8601(c.stopTime),
    current: Cesium.JulianDate.toIso8601(c.currentTime),
    version: Cesium.VERSION,
    webgl2: window.__viewer ? window.__viewer.scene.context.webgl2 : null,
    entities: window.__ds.entities.values.map((x) => x.id),
  };
};
