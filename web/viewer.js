// The arealight viewer: a live session of the chosen scene, steered by mouse, wheel and touch,
// with controls generated from the render settings' JSON Schema. Query parameters: scene, size
// (e.g. 128 or 160x120), interactive (VPLs while the camera moves; 0: off), token.
import { Arealight, ArealightError } from "/web/arealight.js";

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);

/** Everything the page knows; `window.arealightViewer` for the console and the browser tests. */
const state = {
  client: new Arealight({ token: params.get("token") || localStorage.getItem("arealight.token") || "" }),
  scene: null, // the scene's summary
  session: null,
  orbit: { target: [0, 0, 0], yaw: 0, pitch: 0, distance: 3, fov: 45, up: [0, 1, 0] },
  dirty: false, // the camera moved since the last update sent
  sending: false, // an update is in flight; the latest camera goes next
  frameScheduled: false,
  updatesSent: 0,
  streamAbort: null,
  playing: false, // a camera path is on screen instead of the session
  pathsPlayed: 0,
  frames: 0,
  sceneFrames: 0, // frames drawn since the scene was opened
  last: null, // {index, quality, sceneTime, timings, receivedAt, cameraVersion}
  history: [], // the last frames' stage timings
  marks: [],
  texturesSent: 0,
  texturePump: null,
  schema: null,
};
window.arealightViewer = state;
state.cameraOf = () => cameraOf();
state.ticks = 0; // animation frames seen, so a test can compare camera updates with them
const tick = () => { state.ticks++; requestAnimationFrame(tick); };
requestAnimationFrame(tick);

function showError(e) {
  $("error").textContent = e ? (e.field ? `${e.field}: ` : "") + (e.message || String(e)) : "";
  if (e) console.error(e);
}

function sub(a, b) { return a.map((v, i) => v - b[i]); }
function add(a, b) { return a.map((v, i) => v + b[i]); }
function scale(a, s) { return a.map((v) => v * s); }
function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
function normalize(a) { const l = Math.hypot(...a) || 1; return scale(a, 1 / l); }

// --- camera -------------------------------------------------------------------------------------

function orbitFromCamera(cam) {
  const off = sub(cam.eye, cam.target);
  const distance = Math.hypot(...off) || 1;
  state.orbit = {
    target: cam.target.slice(),
    distance,
    yaw: Math.atan2(off[0], off[2]),
    pitch: Math.asin(Math.max(-1, Math.min(1, off[1] / distance))),
    fov: cam.fov,
    up: [0, 1, 0],
  };
}

/** The camera the orbit gives, as a session camera update. */
function cameraOf(o = state.orbit) {
  const dir = [Math.sin(o.yaw) * Math.cos(o.pitch), Math.sin(o.pitch), Math.cos(o.yaw) * Math.cos(o.pitch)];
  const round = (v) => v.map((x) => Math.round(x * 1e5) / 1e5);
  return { eye: round(add(o.target, scale(dir, o.distance))), target: round(o.target), up: o.up, fov: o.fov };
}

// At most one camera update per animation frame, and never two in flight: the latest camera wins.
function cameraMoved() {
  state.dirty = true;
  if (!state.frameScheduled) {
    state.frameScheduled = true;
    requestAnimationFrame(sendCamera);
  }
}

async function sendCamera() {
  state.frameScheduled = false;
  if (!state.dirty || state.sending || !state.session) return;
  state.dirty = false;
  state.sending = true;
  try {
    await state.client.updateSession(state.scene.id, state.session.id, cameraOf());
    state.updatesSent++;
  } catch (e) {
    showError(e);
  } finally {
    state.sending = false;
    if (state.dirty) cameraMoved();
  }
}

function installCameraControls(canvas) {
  const pointers = new Map();
  let pinch = null;
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("pointerdown", (e) => {
    canvas.setPointerCapture(e.pointerId);
    pointers.set(e.pointerId, { x: e.clientX, y: e.clientY, button: e.button, shift: e.shiftKey });
    canvas.classList.add("dragging");
    pinch = null;
  });
  const end = (e) => {
    pointers.delete(e.pointerId);
    pinch = null;
    if (!pointers.size) canvas.classList.remove("dragging");
  };
  canvas.addEventListener("pointerup", end);
  canvas.addEventListener("pointercancel", end);
  canvas.addEventListener("pointermove", (e) => {
    const p = pointers.get(e.pointerId);
    if (!p) return;
    const dx = e.clientX - p.x, dy = e.clientY - p.y;
    p.x = e.clientX;
    p.y = e.clientY;
    const o = state.orbit;
    if (pointers.size === 2) {
      // Two fingers: their distance zooms, their midpoint pans.
      const [a, b] = [...pointers.values()];
      const d = Math.hypot(a.x - b.x, a.y - b.y);
      if (pinch) o.distance = Math.max(1e-3, o.distance * (pinch / Math.max(d, 1)));
      pinch = d;
      pan(dx / 2, dy / 2);
    } else if (p.button === 2 || p.button === 1 || p.shift) {
      pan(dx, dy);
    } else {
      o.yaw -= dx * 0.01;
      o.pitch = Math.max(-1.5, Math.min(1.5, o.pitch + dy * 0.01));
    }
    cameraMoved();
  });
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    state.orbit.distance = Math.max(1e-3, state.orbit.distance * Math.exp(e.deltaY * 0.001));
    cameraMoved();
  }, { passive: false });
}

function pan(dx, dy) {
  const o = state.orbit;
  const cam = cameraOf(o);
  const forward = normalize(sub(cam.target, cam.eye));
  const right = normalize(cross(forward, o.up));
  const up = cross(right, forward);
  const k = o.distance * Math.tan((o.fov * Math.PI) / 360) * 2 / ($("view").clientHeight || 256);
  o.target = add(o.target, add(scale(right, -dx * k), scale(up, dy * k)));
}

// --- frames ---------------------------------------------------------------------------------------

function draw(frame) {
  const canvas = $("view");
  if (canvas.width !== frame.image.width || canvas.height !== frame.image.height) {
    canvas.width = frame.image.width;
    canvas.height = frame.image.height;
  }
  canvas.getContext("2d").drawImage(frame.image, 0, 0);
  frame.image.close();
  state.frames++;
  state.sceneFrames++;
  state.last = { index: frame.index, quality: frame.quality, sceneTime: frame.sceneTime,
    timings: frame.timings, receivedAt: performance.now() };
  $("quality").textContent = `quality ${frame.quality.step}/${frame.quality.steps}`;
  $("frame-index").textContent = `frame ${frame.index}`;
  state.history.push(frame.timings.filter((t) => Number.isFinite(t.ms)));
  if (state.history.length > 60) state.history.shift();
  drawChart();
}

async function showStream(frames, signal) {
  try {
    for await (const frame of frames) {
      if (signal.aborted) break;
      draw(frame);
    }
  } catch (e) {
    if (!signal.aborted) showError(e);
  }
}

function watchSession() {
  if (state.streamAbort) state.streamAbort.abort();
  const abort = new AbortController();
  state.streamAbort = abort;
  return showStream(state.client.streamSession(state.scene.id, state.session.id, { signal: abort.signal }),
    abort.signal);
}

// --- chart ----------------------------------------------------------------------------------------

const colours = ["#e6194b", "#3cb44b", "#ffe119", "#4363d8", "#f58231", "#911eb4", "#46f0f0",
  "#f032e6", "#bcf60c", "#fabebe", "#008080", "#e6beff", "#9a6324", "#aaffc3"];
const stageColour = new Map();
function colourOf(name) {
  if (!stageColour.has(name)) stageColour.set(name, colours[stageColour.size % colours.length]);
  return stageColour.get(name);
}

/** Stacked bars of the last frames' stage timings (the pipeline's stages; queue/encode aside). */
function drawChart() {
  const canvas = $("chart");
  const g = canvas.getContext("2d");
  g.clearRect(0, 0, canvas.width, canvas.height);
  const stages = (t) => t.filter((s) => s.name !== "queue" && s.name !== "encode" && s.name !== "total");
  // Scaled to the 90th percentile of the frames' totals: one slow frame (a shader compiled on
  // first use) must not flatten the rest; its bar is clipped.
  const totals = state.history.map((t) => stages(t).reduce((a, s) => a + s.ms, 0)).sort((a, b) => a - b);
  const max = Math.max(1, totals[Math.floor(0.9 * (totals.length - 1))] || 1);
  const w = canvas.width / 60;
  state.history.forEach((t, i) => {
    let y = canvas.height;
    for (const s of stages(t)) {
      const h = (s.ms / max) * (canvas.height - 14);
      g.fillStyle = colourOf(s.name);
      g.fillRect(i * w, y - h, w - 1, h);
      y -= h;
    }
  });
  g.fillStyle = "#ccc";
  g.fillText(`${max.toFixed(1)} ms`, 4, 10);
  const legend = $("legend");
  const names = [...new Set(state.history.flatMap((t) => stages(t).map((s) => s.name)))];
  const text = names.join(",");
  if (legend.dataset.names !== text) {
    legend.dataset.names = text;
    legend.replaceChildren(...names.map((n) => {
      const span = document.createElement("span");
      span.className = "stage";
      const sw = document.createElement("i");
      sw.style.background = colourOf(n);
      span.append(sw, n);
      return span;
    }));
  }
}

// --- controls from the schema ---------------------------------------------------------------------

function control(name, schema, value, onChange) {
  const label = document.createElement("label");
  label.textContent = name;
  if (schema.description) label.title = schema.description;
  let input;
  if (schema.enum) {
    input = document.createElement("select");
    for (const v of schema.enum) input.add(new Option(String(v), String(v)));
  } else if (schema.type === "boolean") {
    input = document.createElement("input");
    input.type = "checkbox";
  } else {
    input = document.createElement("input");
    input.type = "number";
    if (schema.minimum !== undefined) input.min = schema.minimum;
    if (schema.maximum !== undefined) input.max = schema.maximum;
    input.step = schema.type === "integer" ? "1" : "any";
  }
  input.name = name;
  input.dataset.setting = name;
  const set = (v) => {
    if (input.type === "checkbox") input.checked = Boolean(v);
    else if (typeof v === "number" && !Number.isInteger(v)) input.value = String(Number(v.toPrecision(6)));
    else if (v !== undefined && v !== null) input.value = String(v);
  };
  set(value);
  input.addEventListener("change", () => {
    let v = input.type === "checkbox" ? input.checked : input.value;
    if (schema.type === "integer") v = parseInt(v, 10);
    else if (schema.type === "number") v = Number(v);
    onChange(v);
  });
  label.append(input);
  return { label, set };
}

const settingInputs = new Map();

async function buildControls() {
  const [settings, common] = await Promise.all([
    state.client.json("/v1/schemas/settings.json"),
    state.client.json("/v1/schemas/common.json"),
  ]);
  state.schema = settings;
  const box = $("settings");
  box.replaceChildren();
  for (const [name, schema] of Object.entries(settings.properties)) {
    const c = control(name, schema, undefined, (v) => updateSettings({ settings: { [name]: v } }));
    settingInputs.set(name, c);
    box.append(c.label);
  }
  const frame = $("frame-controls");
  frame.replaceChildren();
  const fields = {
    view: (common.$defs || common.definitions).view,
    width: { type: "integer", minimum: 1 },
    height: { type: "integer", minimum: 1 },
    interactive_vpls: { type: "integer", minimum: 0, description: "VPLs while the camera moves (0: off)" },
    animate: { type: "boolean", description: "node animations play (off: they hold at the session's time)" },
  };
  for (const [name, schema] of Object.entries(fields)) {
    const c = control(name, schema, undefined, (v) => updateSettings({ [name]: v }));
    settingInputs.set(name, c);
    frame.append(c.label);
  }
}

function showSession(s) {
  state.session = s;
  for (const [name, value] of Object.entries(s.settings)) settingInputs.get(name)?.set(value);
  for (const name of ["view", "width", "height", "interactive_vpls", "animate"]) settingInputs.get(name)?.set(s[name]);
}

async function updateSettings(update) {
  try {
    showError(null);
    showSession(await state.client.updateSession(state.scene.id, state.session.id, update));
  } catch (e) {
    showError(e);
  }
}

// --- scenes ---------------------------------------------------------------------------------------

function defaultSize() {
  const m = /^(\d+)(?:x(\d+))?$/.exec(params.get("size") || "256");
  return m ? [Number(m[1]), Number(m[2] || m[1])] : [256, 256];
}

async function refreshScenes(select) {
  const scenes = await state.client.listScenes();
  const sel = $("scene");
  sel.replaceChildren(...scenes.map((s) => new Option(`${s.id} (${s.name || "unnamed"})`, s.id)));
  if (select) sel.value = select;
  return scenes;
}

async function openScene(id) {
  if (state.streamAbort) state.streamAbort.abort();
  if (state.session && state.scene) {
    state.client.deleteSession(state.scene.id, state.session.id).catch(() => {});
  }
  state.scene = await state.client.getScene(id);
  state.sceneFrames = 0;
  const s = state.scene;
  $("scene-info").textContent = `${s.triangles} triangles, ${s.lights.length} lights`;
  $("warnings").replaceChildren(...(s.warnings || []).map((w) => {
    const li = document.createElement("li");
    li.textContent = w;
    return li;
  }));
  $("light").replaceChildren(...s.lights.map((l) => new Option(l.name || `light ${l.index}`, String(l.index))));
  const [width, height] = defaultSize();
  const old = state.session;
  const request = { width: old ? old.width : width, height: old ? old.height : height,
    interactive_vpls: old ? old.interactive_vpls : Number(params.get("interactive") ?? 32),
    animate: old ? old.animate : params.get("animate") !== "0" };
  if (old) request.settings = old.settings;
  let session;
  try {
    session = await state.client.createSession(s.id, request);
  } catch (e) {
    // The old scene's settings may not suit this one's limits: fall back to the defaults.
    delete request.settings;
    session = await state.client.createSession(s.id, request);
  }
  showSession(session);
  orbitFromCamera(session.camera);
  state.marks = [];
  $("marks").textContent = "0 views marked";
  watchSession();
}

async function upload(files) {
  try {
    showError(null);
    const scene = await state.client.uploadScene([...files]);
    await refreshScenes(scene.id);
    await openScene(scene.id);
  } catch (e) {
    showError(e);
  }
}

// --- light textures ---------------------------------------------------------------------------------

async function sendTexture(blob) {
  const light = $("light").value;
  await state.client.setLightTexture(state.scene.id, light, blob);
  state.texturesSent++;
  $("texture-status").textContent = `${state.texturesSent} textures sent`;
}

/** Plays the video element to a light: drawn at 64-256 px and sent a few times a second. */
function pumpVideo() {
  stopPump();
  const video = $("video");
  const canvas = document.createElement("canvas");
  let busy = false;
  state.texturePump = setInterval(async () => {
    if (busy || video.readyState < 2 || !state.scene) return;
    const size = Math.max(64, Math.min(256, Number($("texture-size").value) || 128));
    const aspect = video.videoWidth && video.videoHeight ? video.videoWidth / video.videoHeight : 1;
    canvas.width = aspect >= 1 ? size : Math.max(1, Math.round(size * aspect));
    canvas.height = aspect >= 1 ? Math.max(1, Math.round(size / aspect)) : size;
    canvas.getContext("2d").drawImage(video, 0, 0, canvas.width, canvas.height);
    busy = true;
    try {
      const blob = await new Promise((r) => canvas.toBlob(r, "image/png"));
      await sendTexture(blob);
    } catch (e) {
      showError(e);
    } finally {
      busy = false;
    }
  }, 250);
}

function stopPump() {
  if (state.texturePump) clearInterval(state.texturePump);
  state.texturePump = null;
}

function stopVideo() {
  stopPump();
  const video = $("video");
  video.pause();
  if (video.srcObject) video.srcObject.getTracks().forEach((t) => t.stop());
  video.srcObject = null;
  video.removeAttribute("src");
  video.classList.remove("playing");
}

// --- paths and downloads ----------------------------------------------------------------------------

async function playPath() {
  if (state.marks.length < 2) {
    showError(new Error("mark at least two views"));
    return;
  }
  const step = Number($("path-step").value) || 1;
  const path = await state.client.createPath(state.scene.id, {
    keyframes: state.marks.map((m, i) => ({ time: i * step, eye: m.eye, target: m.target, fov: m.fov })),
    up: state.orbit.up,
  });
  if (state.streamAbort) state.streamAbort.abort();
  const abort = new AbortController();
  state.streamAbort = abort;
  state.playing = true;
  const s = state.session;
  const query = { fps: 15, size: `${s.width}x${s.height}`, view: s.view, signal: abort.signal };
  for (const [k, v] of Object.entries(s.settings)) query[k] = v;
  await showStream(state.client.streamPath(state.scene.id, path.id, query), abort.signal);
  state.playing = false;
  state.pathsPlayed++;
  if (!abort.signal.aborted) watchSession();
}

async function download(format) {
  try {
    const s = state.session;
    const { blob } = await state.client.render(state.scene.id, {
      ...cameraOf(), width: s.width, height: s.height, settings: s.settings, view: s.view, format,
    });
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = `${state.scene.id}-${Date.now()}.${format}`;
    a.click();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
  } catch (e) {
    showError(e);
  }
}

// --- wiring -------------------------------------------------------------------------------------------

async function main() {
  $("token").value = state.client.token;
  $("token").addEventListener("change", async () => {
    state.client.token = $("token").value;
    localStorage.setItem("arealight.token", state.client.token);
    await start();
  });
  $("scene").addEventListener("change", () => openScene($("scene").value).catch(showError));
  $("files").addEventListener("change", () => upload($("files").files));
  const drop = $("drop");
  drop.addEventListener("dragover", (e) => { e.preventDefault(); drop.classList.add("over"); });
  drop.addEventListener("dragleave", () => drop.classList.remove("over"));
  drop.addEventListener("drop", (e) => {
    e.preventDefault();
    drop.classList.remove("over");
    upload(e.dataTransfer.files);
  });
  $("light-image").addEventListener("change", async () => {
    const f = $("light-image").files[0];
    if (!f) return;
    stopVideo();
    const type = f.type || (/\.exr$/i.test(f.name) ? "image/x-exr" : "image/png");
    await sendTexture(new Blob([f], { type })).catch(showError);
  });
  $("light-video").addEventListener("change", async () => {
    const f = $("light-video").files[0];
    if (!f) return;
    stopVideo();
    const video = $("video");
    video.src = URL.createObjectURL(f);
    video.classList.add("playing");
    await video.play().catch(showError);
    pumpVideo();
  });
  $("webcam").addEventListener("click", async () => {
    try {
      stopVideo();
      const video = $("video");
      video.srcObject = await navigator.mediaDevices.getUserMedia({ video: true });
      video.classList.add("playing");
      await video.play();
      pumpVideo();
    } catch (e) {
      showError(e);
    }
  });
  $("stop-video").addEventListener("click", stopVideo);
  $("mark").addEventListener("click", () => {
    state.marks.push(cameraOf());
    $("marks").textContent = `${state.marks.length} views marked`;
  });
  $("clear-marks").addEventListener("click", () => {
    state.marks = [];
    $("marks").textContent = "0 views marked";
  });
  $("play").addEventListener("click", () => playPath().catch(showError));
  $("download-png").addEventListener("click", () => download("png"));
  $("download-exr").addEventListener("click", () => download("exr"));
  installCameraControls($("view"));
  await start();
}

async function start() {
  try {
    showError(null);
    await buildControls();
    const scenes = await refreshScenes();
    const wanted = params.get("scene") || "demo";
    const id = scenes.some((s) => s.id === wanted) ? wanted : scenes[0]?.id;
    if (!id) return;
    $("scene").value = id;
    await openScene(id);
    state.ready = true;
  } catch (e) {
    showError(e instanceof ArealightError && e.status === 401 ? new Error("enter the daemon's token") : e);
  }
}

main();
