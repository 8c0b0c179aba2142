// arealight.js: an ES module client for arealightd. No dependencies, no build step.
//
//   import { Arealight } from "/web/arealight.js";
//   const al = new Arealight({ baseUrl: "http://127.0.0.1:8080", token: "secret" });
//   const session = await al.createSession("demo", { width: 256, height: 256 });
//   for await (const frame of al.streamSession("demo", session.id)) draw(frame.image);
//
// Streams are read with fetch and a ReadableStream multipart parser, so the bearer token travels
// in the Authorization header, never in the URL.

/**
 * @typedef {{name: string, ms: number}} StageTiming
 * @typedef {{step: number, steps: number}} QualityStep
 *   Step `steps` is the session's full settings; step 1 the interactive frame after a change.
 * @typedef {{
 *   image: ImageBitmap, blob: Blob, index: number, sceneTime: number,
 *   timings: StageTiming[], quality: QualityStep
 * }} StreamFrame
 * @typedef {[number, number, number]} Vec3
 * @typedef {{name?: string, eye?: Vec3, target?: Vec3, up?: Vec3, fov?: number}} CameraSpec
 * @typedef {Object<string, number|string>} Settings  Render settings (proto/schemas/settings.json).
 * @typedef {{
 *   camera?: string|CameraSpec, eye?: Vec3, target?: Vec3, up?: Vec3, fov?: number,
 *   width?: number, height?: number, settings?: Settings, view?: string, time?: number
 * }} FrameRequest
 * @typedef {FrameRequest & {interactive_vpls?: number, animate?: boolean}} SessionRequest
 * @typedef {{id: string, scene: string, stream: string, camera: Object, width: number,
 *   height: number, view: string, settings: Settings, interactive_vpls: number,
 *   quality_steps: number}} Session
 * @typedef {{name: string, type: 'point'|'spot'|'directional', color: Vec3, intensity: number,
 *   range: number|null, inner_cone_angle: number|null, outer_cone_angle: number|null,
 *   position: Vec3, direction: Vec3}} PunctualLight
 * @typedef {{id: string, name: string, triangles: number, vertices: number, lights: Object[],
 *   punctual_lights: PunctualLight[],
 *   cameras: Object[], animations: Object[], bounds: {min: Vec3, max: Vec3}, warnings: string[],
 *   ignored_extensions: string[], bytes: number, gpu_bytes: number,
 *   cpu_backend_bytes: number}} Scene
 * @typedef {{id: string, scene: string, start: number, duration: number,
 *   keyframes: number|null, animation: string|null, stream: string}} CameraPathInfo
 * @typedef {{time: number, eye: Vec3, target: Vec3, up?: Vec3, fov?: number}} Keyframe
 * @typedef {{blob: Blob, timings: StageTiming[]}} RenderResult
 */

/** An error answer of the daemon: `status`, and the JSON body's `code`, `message`, `field`. */
export class ArealightError extends Error {
  /** @param {number} status @param {{code?: string, message?: string, field?: string}} body */
  constructor(status, body) {
    super(body.message || `HTTP ${status}`);
    this.status = status;
    this.code = body.code || "error";
    this.field = body.field || "";
  }
}

/**
 * "gbuffer;dur=1.8, gather;dur=2" -> [{name: "gbuffer", ms: 1.8}, {name: "gather", ms: 2}].
 * @param {string|null} header
 * @returns {StageTiming[]}
 */
export function parseServerTiming(header) {
  if (!header) return [];
  return header.split(",").map((item) => {
    const [name, ...params] = item.trim().split(";");
    const dur = params.map((p) => p.trim()).find((p) => p.startsWith("dur="));
    return { name: name.trim(), ms: dur ? Number(dur.slice(4)) : NaN };
  }).filter((t) => t.name);
}

/** "2/3" -> {step: 2, steps: 3}; absent -> 1/1. @param {string|null} v @returns {QualityStep} */
export function parseQualityStep(v) {
  const m = /^(\d+)\/(\d+)$/.exec((v || "").trim());
  return m ? { step: Number(m[1]), steps: Number(m[2]) } : { step: 1, steps: 1 };
}

const encoder = new TextEncoder();
const decoder = new TextDecoder();

/** @param {Uint8Array} hay @param {Uint8Array} needle @param {number} from */
function indexOf(hay, needle, from) {
  outer: for (let i = from; i <= hay.length - needle.length; i++) {
    for (let j = 0; j < needle.length; j++) if (hay[i + j] !== needle[j]) continue outer;
    return i;
  }
  return -1;
}

/**
 * Reads a multipart/x-mixed-replace body part by part, each as soon as its bytes are in.
 * @param {ReadableStream<Uint8Array>} body
 * @param {string} boundary
 * @returns {AsyncGenerator<{headers: Headers, body: Uint8Array}>}
 */
export async function* readMultipart(body, boundary) {
  const delim = encoder.encode("--" + boundary);
  const crlf2 = encoder.encode("\r\n\r\n");
  const reader = body.getReader();
  let buf = new Uint8Array(0); // what is left after the last part
  const more = async () => {
    const { done, value } = await reader.read();
    if (done) return false;
    const next = new Uint8Array(buf.length + value.length);
    next.set(buf);
    next.set(value, buf.length);
    buf = next;
    return true;
  };
  try {
    for (;;) {
      let start;
      while ((start = indexOf(buf, delim, 0)) < 0 || buf.length < start + delim.length + 2) {
        if (!(await more())) return;
      }
      const after = start + delim.length;
      if (buf[after] === 45 && buf[after + 1] === 45) return; // "--": the close delimiter
      let headEnd;
      while ((headEnd = indexOf(buf, crlf2, after)) < 0) {
        if (!(await more())) return;
      }
      const headers = new Headers();
      for (const line of decoder.decode(buf.subarray(after, headEnd)).split("\r\n")) {
        const colon = line.indexOf(":");
        if (colon > 0) headers.set(line.slice(0, colon).trim(), line.slice(colon + 1).trim());
      }
      if (!headers.has("Content-Length")) {
        buf = buf.slice(headEnd + 2); // an empty part (a stream that ended early)
        continue;
      }
      const end = headEnd + 4 + Number(headers.get("Content-Length"));
      while (buf.length < end) {
        if (!(await more())) return;
      }
      const part = buf.slice(headEnd + 4, end);
      buf = buf.slice(end);
      yield { headers, body: part };
    }
  } finally {
    reader.cancel().catch(() => {});
  }
}

/** The arealightd client. Every method returns a promise; errors are ArealightError. */
export class Arealight {
  /**
   * @param {{baseUrl?: string, token?: string, fetch?: typeof fetch}} [options]
   *   baseUrl: the daemon (default: this page's origin); token: its --token, if it has one.
   */
  constructor(options = {}) {
    this.baseUrl = (options.baseUrl || "").replace(/\/$/, "");
    this.token = options.token || "";
    this._fetch = options.fetch || globalThis.fetch.bind(globalThis);
  }

  /** @param {string} path @param {RequestInit} [init] @returns {Promise<Response>} */
  async request(path, init = {}) {
    const headers = new Headers(init.headers || {});
    if (this.token) headers.set("Authorization", "Bearer " + this.token);
    const res = await this._fetch(this.baseUrl + path, { ...init, headers });
    if (!res.ok) {
      let body = {};
      try {
        body = (await res.json()).error || {};
      } catch {
        body = {};
      }
      throw new ArealightError(res.status, body);
    }
    return res;
  }

  /** @param {string} path @param {string} method @param {Object} [body] */
  async json(path, method = "GET", body = undefined) {
    const init = { method };
    if (body !== undefined) {
      init.body = JSON.stringify(body);
      init.headers = { "Content-Type": "application/json" };
    }
    const res = await this.request(path, init);
    return res.status === 204 ? null : res.json();
  }

  /** @returns {Promise<Object>} the daemon's status and GL device */
  health() {
    return this.json("/v1/health");
  }

  /** The render settings' JSON Schema (what the viewer builds its controls from). */
  settingsSchema() {
    return this.json("/v1/schemas/settings.json");
  }

  /** @returns {Promise<Scene[]>} */
  async listScenes() {
    return (await this.json("/v1/scenes")).scenes;
  }

  /** @param {string} id @returns {Promise<Scene>} */
  getScene(id) {
    return this.json(`/v1/scenes/${encodeURIComponent(id)}`);
  }

  /**
   * Uploads a scene: one .glb/.gltf Blob, or several files (a .gltf with its .bin and images) as
   * one multipart upload. With `id` the scene is put under that id (replacing one), else the
   * daemon picks it.
   * @param {Blob|File|Array<File>} files
   * @param {{id?: string}} [options]
   * @returns {Promise<Scene>}
   */
  uploadScene(files, options = {}) {
    const list = Array.isArray(files) ? files : [files];
    let body, type;
    if (list.length === 1 && !(list[0].name || "").toLowerCase().endsWith(".gltf")) {
      body = list[0];
      type = "model/gltf-binary";
    } else if (list.length === 1) {
      body = list[0];
      type = "model/gltf+json";
    } else {
      body = new FormData();
      for (const f of list) {
        const name = f.name || "scene.glb";
        const isScene = /\.(gltf|glb)$/i.test(name);
        body.append(isScene ? "scene" : "file", f, name);
      }
    }
    const init = { method: options.id ? "PUT" : "POST", body };
    if (type) init.headers = { "Content-Type": type };
    const path = options.id ? `/v1/scenes/${encodeURIComponent(options.id)}` : "/v1/scenes";
    return this.request(path, init).then((r) => r.json());
  }

  /** @param {string} id @returns {Promise<null>} */
  deleteScene(id) {
    return this.json(`/v1/scenes/${encodeURIComponent(id)}`, "DELETE");
  }

  /** @param {string} scene @returns {Promise<Object[]>} the scene's area lights */
  async listLights(scene) {
    return (await this.json(`/v1/scenes/${encodeURIComponent(scene)}/lights`)).lights;
  }

  /** @param {string} scene @returns {Promise<Object[]>} the scene's nodes with their transforms */
  async listNodes(scene) {
    return (await this.json(`/v1/scenes/${encodeURIComponent(scene)}/nodes`)).nodes;
  }

  /**
   * Places a node (by index or name): the primitives it carries move from the next frame.
   * @param {string} scene @param {string|number} node
   * @param {{translation?: Vec3, rotation?: number[], scale?: Vec3, matrix?: number[],
   *          reset?: true}} placement
   * @returns {Promise<Object>} the node
   */
  placeNode(scene, node, placement) {
    return this.json(
      `/v1/scenes/${encodeURIComponent(scene)}/nodes/${encodeURIComponent(String(node))}`, "PATCH",
      placement);
  }

  /**
   * Adds a rectangular area light.
   * @param {string} scene
   * @param {{name?: string, position: Vec3, size: [number, number], normal?: Vec3, up?: Vec3,
   *   color?: Vec3, strength?: number, texture?: string}} light
   */
  addLight(scene, light) {
    return this.json(`/v1/scenes/${encodeURIComponent(scene)}/lights`, "POST", light);
  }

  /**
   * Sets a light's emissive texture: a PNG/JPEG/EXR image, or an MP4 video played by scene time.
   * @param {string} scene
   * @param {string|number} light  index or name
   * @param {Blob} image  its type (image/png, image/jpeg, image/x-exr, video/mp4) is sent
   */
  async setLightTexture(scene, light, image) {
    const res = await this.request(
      `/v1/scenes/${encodeURIComponent(scene)}/lights/${encodeURIComponent(light)}/texture`,
      { method: "PUT", body: image, headers: { "Content-Type": image.type || "image/png" } });
    return res.json();
  }

  /**
   * Renders one frame.
   * @param {string} scene
   * @param {FrameRequest & {format?: "png"|"jpeg"|"exr"}} request
   * @returns {Promise<RenderResult>}
   */
  async render(scene, request = {}) {
    const res = await this.request(`/v1/scenes/${encodeURIComponent(scene)}/render`, {
      method: "POST",
      body: JSON.stringify(request),
      headers: { "Content-Type": "application/json", Accept: "image/*" },
    });
    return { blob: await res.blob(), timings: parseServerTiming(res.headers.get("Server-Timing")) };
  }

  /**
   * Creates a camera path from keyframes or a glTF animation.
   * @param {string} scene
   * @param {{keyframes?: Keyframe[], animation?: string, up?: Vec3}} path
   * @returns {Promise<CameraPathInfo>}
   */
  createPath(scene, path) {
    return this.json(`/v1/scenes/${encodeURIComponent(scene)}/paths`, "POST", path);
  }

  /** @param {string} scene @param {string} id @returns {Promise<CameraPathInfo>} */
  getPath(scene, id) {
    return this.json(`/v1/scenes/${encodeURIComponent(scene)}/paths/${encodeURIComponent(id)}`);
  }

  /** @param {string} scene @returns {Promise<CameraPathInfo[]>} */
  async listPaths(scene) {
    return (await this.json(`/v1/scenes/${encodeURIComponent(scene)}/paths`)).paths;
  }

  /** @param {string} scene @param {SessionRequest} request @returns {Promise<Session>} */
  createSession(scene, request = {}) {
    return this.json(`/v1/scenes/${encodeURIComponent(scene)}/sessions`, "POST", request);
  }

  /** @param {string} scene @param {string} id @returns {Promise<Session>} */
  getSession(scene, id) {
    return this.json(`/v1/scenes/${encodeURIComponent(scene)}/sessions/${encodeURIComponent(id)}`);
  }

  /**
   * Moves a session's camera or changes its settings (fields given replace the session's).
   * @param {string} scene @param {string} id @param {SessionRequest} update
   * @returns {Promise<Session>}
   */
  updateSession(scene, id, update) {
    return this.json(
      `/v1/scenes/${encodeURIComponent(scene)}/sessions/${encodeURIComponent(id)}/camera`, "PUT",
      update);
  }

  /** @param {string} scene @param {string} id @returns {Promise<null>} */
  deleteSession(scene, id) {
    return this.json(
      `/v1/scenes/${encodeURIComponent(scene)}/sessions/${encodeURIComponent(id)}`, "DELETE");
  }

  /**
   * A live session's frames: one on each change, then better ones while the view is still.
   * @param {string} scene @param {string} id
   * @param {{max_frames?: number, quality?: number, signal?: AbortSignal}} [options]
   * @returns {AsyncGenerator<StreamFrame>}
   */
  streamSession(scene, id, options = {}) {
    const { signal, ...query } = options;
    return this.stream(
      `/v1/scenes/${encodeURIComponent(scene)}/sessions/${encodeURIComponent(id)}/stream`, query,
      signal);
  }

  /**
   * A camera path's frames.
   * @param {string} scene @param {string} id
   * @param {{fps?: number, frames?: number, size?: string, quality?: number,
   *   signal?: AbortSignal} & Settings} [options]  size "WxH" and any render setting
   * @returns {AsyncGenerator<StreamFrame>}
   */
  streamPath(scene, id, options = {}) {
    const { signal, ...query } = options;
    return this.stream(
      `/v1/scenes/${encodeURIComponent(scene)}/paths/${encodeURIComponent(id)}/stream`, query,
      signal);
  }

  /**
   * Any multipart JPEG stream of the daemon, as decoded frames.
   * @param {string} path @param {Object<string, string|number>} query @param {AbortSignal} [signal]
   * @returns {AsyncGenerator<StreamFrame>}
   */
  async *stream(path, query = {}, signal = undefined) {
    const qs = new URLSearchParams(Object.entries(query).map(([k, v]) => [k, String(v)]));
    const res = await this.request(path + (qs.toString() ? "?" + qs : ""), { signal });
    const type = res.headers.get("Content-Type") || "";
    const m = /boundary=("?)([^";]+)\1/.exec(type);
    if (!m) throw new ArealightError(500, { message: "not a multipart stream: " + type });
    for await (const part of readMultipart(res.body, m[2])) {
      if (part.headers.has("X-Frame-Repeat")) continue; // the frame before, again, for <img>
      const blob = new Blob([part.body], { type: part.headers.get("Content-Type") || "image/jpeg" });
      yield {
        image: await createImageBitmap(blob),
        blob,
        index: Number(part.headers.get("X-Frame-Index")),
        sceneTime: Number(part.headers.get("X-Scene-Time")),
        timings: parseServerTiming(part.headers.get("Server-Timing")),
        quality: parseQualityStep(part.headers.get("X-Quality-Step")),
      };
    }
  }
}
