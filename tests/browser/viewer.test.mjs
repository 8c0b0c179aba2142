// The web viewer in a real headless Chromium against a real arealightd: the page, uploads, live
// frames, camera drags, progressive quality, a video as a light texture, the timing chart, paths.
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { after, before, describe, test } from "node:test";
import {
  launch, meanAbsDiff, pagePixels, redMinusBlue, screenshots, sharedScenes, spread, startDaemon,
} from "./support.mjs";

let daemon, browser, page;
const tmp = mkdtempSync(join(tmpdir(), "arealight-browser-"));

const viewer = (fn, arg) => page.evaluate(fn, arg);
const frames = () => viewer(() => window.arealightViewer.frames);
const view = () => viewer(() => window.__px.view());
const shot = (name) => page.screenshot({ path: join(screenshots, `viewer-${name}.png`) });

/** Waits until the still view has reached its last quality step; returns that frame's pixels. */
async function settled(timeout = 60000) {
  await page.waitForFunction(() => {
    const v = window.arealightViewer;
    return v.last && v.last.quality.step === v.last.quality.steps && !v.dirty && !v.sending &&
      performance.now() - v.last.receivedAt > 300;
  }, null, { timeout, polling: 50 });
  return view();
}

/** A one-shot render, in the page, at the viewer's camera and its session's full settings. */
function oneShot() {
  return viewer(async () => {
    const v = window.arealightViewer;
    const s = v.session;
    const cam = await v.client.getSession(v.scene.id, s.id);
    const { blob } = await v.client.render(v.scene.id, {
      eye: cam.camera.eye, target: cam.camera.target, up: cam.camera.up, fov: cam.camera.fov,
      width: s.width, height: s.height, settings: s.settings, view: s.view, format: "jpeg",
    });
    return window.__px.blob(blob);
  });
}

describe("viewer", () => {
  before(async () => {
    daemon = await startDaemon();
    browser = await launch();
    page = await browser.newPage({ viewport: { width: 900, height: 700 }, hasTouch: true });
    page.on("pageerror", (e) => console.error("page error:", e.message));
    await page.addInitScript(pagePixels);
  });

  after(async () => {
    if (browser) await browser.close();
    if (daemon) assert.equal(await daemon.stop(), 0);
    rmSync(tmp, { recursive: true, force: true });
  });

  test("the page loads and builds a control for every setting of the schema", async () => {
    // animate=0: the demo's moving box holds still, so a still view settles and matches a one-shot
    // render at time 0.
    const res = await page.goto(`${daemon.base}/?size=96&interactive=16&animate=0`);
    assert.equal(res.status(), 200);
    assert.equal(await page.title(), "arealight viewer");
    await page.waitForFunction(() => window.arealightViewer.ready, null, { timeout: 60000 });
    const schema = await (await fetch(`${daemon.base}/v1/schemas/settings.json`)).json();
    const inputs = await page.$$eval("#settings [data-setting]", (els) => els.map((e) => e.dataset.setting));
    assert.deepEqual(inputs, Object.keys(schema.properties));
    const modes = await page.$$eval("select[data-setting=mode] option", (os) => os.map((o) => o.value));
    assert.deepEqual(modes, schema.properties.mode.enum);
    const views = await page.$$eval("select[data-setting=view] option", (os) => os.map((o) => o.value));
    assert.ok(views.includes("albedo") && views.includes("final"), views.join());
  });

  test("frames of the demo arrive, with non-uniform pixels", async () => {
    await page.waitForFunction(() => window.arealightViewer.frames > 0, null, { timeout: 60000 });
    const p = await settled();
    assert.equal(p.w, 96);
    assert.ok(spread(p) > 5, `luminance spread ${spread(p)}`);
    await shot("demo");
  });

  test("the stage names of the frames appear in the chart", async () => {
    const names = await viewer(() => window.arealightViewer.last.timings.map((t) => t.name));
    assert.ok(names.includes("gbuffer"), names.join());
    const legend = await page.$$eval("#legend .stage", (s) => s.map((e) => e.textContent));
    for (const n of names.filter((n) => !["queue", "encode", "total"].includes(n))) {
      assert.ok(legend.includes(n), `${n} in ${legend.join()}`);
    }
  });

  test("a drag changes the frame within 1 s; the still view ends equal to a one-shot render", async () => {
    const before = await settled();
    const shown = await frames();
    const [updates0, ticks0] = await viewer(() => [window.arealightViewer.updatesSent, window.arealightViewer.ticks]);
    const box = await (await page.$("#view")).boundingBox();
    const x = box.x + box.width / 2, y = box.y + box.height / 2;
    await page.mouse.move(x, y);
    await page.mouse.down();
    await page.mouse.move(x + 60, y + 10, { steps: 6 });
    await page.mouse.up();
    // A wait bound, not a timing: the first frame of the new pose must be on screen within 1 s.
    await page.waitForFunction(([n, old]) => {
      if (window.arealightViewer.frames <= n) return false;
      const p = window.__px.view();
      let d = 0;
      for (let i = 0; i < p.data.length; i++) d += Math.abs(p.data[i] - old[i]);
      return d / p.data.length > 1;
    }, [shown, before.data], { timeout: 1000, polling: 20 });
    const moved = await settled();
    await shot("after-drag");
    // Six pointer moves, at most one update per animation frame, and the last camera is the one
    // the session has.
    const sent = await viewer(async () => {
      const v = window.arealightViewer;
      const cam = (await v.client.getSession(v.scene.id, v.session.id)).camera;
      const want = v.cameraOf();
      return { updates: v.updatesSent, ticks: v.ticks,
        same: cam.eye.every((x, i) => Math.abs(x - want.eye[i]) < 1e-4) };
    });
    assert.ok(sent.updates - updates0 >= 1, "the drag sent a camera");
    assert.ok(sent.updates - updates0 <= sent.ticks - ticks0, `${sent.updates - updates0} updates in ${sent.ticks - ticks0} frames`);
    assert.equal(sent.same, true, "the latest camera won");
    const q = await viewer(() => window.arealightViewer.last.quality);
    assert.ok(q.steps > 1, `progressive steps ${JSON.stringify(q)}`);
    const reference = await oneShot();
    assert.ok(meanAbsDiff(moved, reference) < 0.5,
      `last step vs one-shot render: ${meanAbsDiff(moved, reference)}`);
    assert.ok(meanAbsDiff(before, reference) > 1, "the reference is of the new pose");
  });

  test("a one-finger touch drag orbits and a wheel zooms", async () => {
    const before = await settled();
    const [updates0, eye0] = await viewer(() => [window.arealightViewer.updatesSent, window.arealightViewer.cameraOf().eye]);
    const box = await (await page.$("#view")).boundingBox();
    const cdp = await page.context().newCDPSession(page);
    const x = box.x + box.width / 2, y = box.y + box.height / 2;
    await cdp.send("Input.dispatchTouchEvent", { type: "touchStart", touchPoints: [{ x, y }] });
    for (let i = 1; i <= 5; i++) {
      await cdp.send("Input.dispatchTouchEvent", { type: "touchMove", touchPoints: [{ x: x - 10 * i, y }] });
    }
    await cdp.send("Input.dispatchTouchEvent", { type: "touchEnd", touchPoints: [] });
    await page.waitForFunction((n) => window.arealightViewer.updatesSent > n, updates0, { timeout: 10000 });
    const orbited = await viewer(() => window.arealightViewer.cameraOf().eye);
    assert.notDeepEqual(orbited, eye0);
    const distance = (e, t) => Math.hypot(...e.map((v, i) => v - t[i]));
    const target = await viewer(() => window.arealightViewer.orbit.target);
    await page.mouse.move(x, y);
    await page.mouse.wheel(0, 300);
    await page.waitForFunction((e) => {
      const v = window.arealightViewer;
      return v.cameraOf().eye.some((c, i) => Math.abs(c - e[i]) > 1e-3) && !v.dirty && !v.sending;
    }, orbited, { timeout: 10000 });
    const zoomed = await viewer(() => window.arealightViewer.cameraOf().eye);
    assert.ok(distance(zoomed, target) > distance(orbited, target), "a wheel down moves the camera back");
    const after = await settled();
    assert.ok(meanAbsDiff(before, after) > 1, "the frame shows the new view");
  });

  test("a plain <img> on a session stream shows each frame when it is sent", async () => {
    const result = await viewer(async () => {
      const v = window.arealightViewer;
      const cam = { eye: [0.3, 1.1, 3.0], target: [0, 0.9, 0] };
      const s = await v.client.createSession("demo", { width: 64, height: 64, ...cam, settings: { vpls: 32 }, animate: false });
      const img = document.createElement("img");
      img.id = "plain";
      img.src = s.stream;
      document.body.append(img);
      const render = async (c) => window.__px.blob((await v.client.render("demo", {
        width: 64, height: 64, ...c, settings: { vpls: 32 }, format: "jpeg" })).blob);
      const diff = (a, b) => {
        let d = 0;
        for (let i = 0; i < a.data.length; i++) d += Math.abs(a.data[i] - b.data[i]);
        return d / a.data.length;
      };
      // Polls (bounded) until the <img> shows `want`; the session sends nothing after it.
      const shows = async (want) => {
        for (let i = 0; i < 300; i++) {
          if (img.naturalWidth === 64 && diff(window.__px.read(img), want) < 1) return true;
          await new Promise((r) => setTimeout(r, 50));
        }
        return false;
      };
      const first = await shows(await render(cam));
      const cam2 = { eye: [-0.5, 1.3, 2.8], target: [0, 0.9, 0] };
      await v.client.updateSession("demo", s.id, cam2);
      const second = await shows(await render(cam2));
      img.remove();
      await v.client.deleteSession("demo", s.id);
      return { first, second };
    });
    assert.deepEqual(result, { first: true, second: true });
  });

  test("a video whose halves alternate colours makes the room's colour follow", async () => {
    const video = join(tmp, "halves.webm");
    // 64x32: left red / right blue for 1.5 s, then swapped, and so on.
    execFileSync("ffmpeg", ["-v", "error", "-y", "-f", "lavfi", "-i", "color=black:s=64x32:r=10:d=12",
      "-vf", "format=rgb24,geq=r='255*eq(lt(X,W/2),eq(mod(floor(T/1.5),2),0))':g=0:" +
        "b='255*eq(lt(X,W/2),eq(mod(floor(T/1.5),2),1))',format=yuv420p",
      "-c:v", "libvpx", "-b:v", "300k", video]);
    // Every frame at the full settings: the colour is then all that changes.
    await page.fill("input[data-setting=interactive_vpls]", "0");
    await page.dispatchEvent("input[data-setting=interactive_vpls]", "change");
    await page.selectOption("#light", { label: "screen" });
    await page.setInputFiles("#light-video", video);
    const samples = [];
    const t0 = Date.now();
    let seen = await frames();
    while (Date.now() - t0 < 9000) {
      await page.waitForTimeout(100);
      const n = await frames();
      if (n === seen) continue;
      seen = n;
      const p = await view();
      // The screen's halves light opposite sides of the room: compare its two image halves.
      samples.push(redMinusBlue(p, 0, 0.5) - redMinusBlue(p, 0.5, 1));
      if (samples.length === 3) await shot("video-a");
    }
    await shot("video-b");
    const sent = await viewer(() => window.arealightViewer.texturesSent);
    await page.click("#stop-video");
    assert.ok(sent >= 4, `${sent} textures sent`);
    assert.ok(samples.length >= 4, `${samples.length} frames`);
    const lo = Math.min(...samples), hi = Math.max(...samples), mid = (lo + hi) / 2;
    assert.ok(hi - lo > 4, `left-right colour swing ${hi - lo}: ${samples.map((s) => s.toFixed(1))}`);
    let crossings = 0;
    for (let i = 1; i < samples.length; i++) if ((samples[i - 1] - mid) * (samples[i] - mid) < 0) crossings++;
    assert.ok(crossings >= 2, `the colour went back and forth: ${samples.map((s) => s.toFixed(1))}`);
  });

  test("an image the user picks lights the room", async () => {
    const png = join(tmp, "green.png");
    execFileSync("ffmpeg", ["-v", "error", "-y", "-f", "lavfi", "-i", "color=0x00ff00:s=32x32", "-frames:v", "1", png]);
    const sent = await viewer(() => window.arealightViewer.texturesSent);
    const shown = await frames();
    await page.setInputFiles("#light-image", png);
    await page.waitForFunction(([s, n]) => window.arealightViewer.texturesSent > s &&
      window.arealightViewer.frames > n, [sent, shown], { timeout: 60000 });
    const p = await settled();
    let r = 0, g = 0, b = 0;
    for (let i = 0; i < p.data.length; i += 4) { r += p.data[i]; g += p.data[i + 1]; b += p.data[i + 2]; }
    assert.ok(g > 1.5 * r && g > 1.5 * b, `a green room: r ${r} g ${g} b ${b}`);
    await shot("green-image");
  });

  test("the webcam (Chromium's fake one) is sent as a light texture", async () => {
    const sent = await viewer(() => window.arealightViewer.texturesSent);
    await page.click("#webcam");
    await page.waitForFunction((s) => window.arealightViewer.texturesSent >= s + 3, sent, { timeout: 30000 });
    await page.click("#stop-video");
    assert.equal(await page.$eval("#error", (e) => e.textContent), "");
  });

  test("marked views play back as a path stream", async () => {
    await page.click("#mark");
    const box = await (await page.$("#view")).boundingBox();
    await page.mouse.move(box.x + 30, box.y + 40);
    await page.mouse.down();
    await page.mouse.move(box.x + 70, box.y + 40, { steps: 4 });
    await page.mouse.up();
    await page.click("#mark");
    await page.fill("#path-step", "0.2");
    const shown = await frames();
    await page.click("#play");
    await page.waitForFunction(() => window.arealightViewer.pathsPlayed === 1, null, { timeout: 120000 });
    assert.equal(await page.$eval("#error", (e) => e.textContent), "");
    // 0.2 s at 15 fps: frames 0..3.
    assert.ok((await frames()) - shown >= 4, `${(await frames()) - shown} path frames`);
  });

  test("the current frame downloads as PNG and as EXR", async () => {
    for (const [button, magic] of [["#download-png", [0x89, 0x50, 0x4e, 0x47]], ["#download-exr", [0x76, 0x2f, 0x31, 0x01]]]) {
      const [download] = await Promise.all([page.waitForEvent("download"), page.click(button)]);
      const file = join(tmp, "frame" + button.slice(-4));
      await download.saveAs(file);
      assert.deepEqual([...readFileSync(file).subarray(0, 4)], magic, button);
    }
  });

  test("a shared scene uploads from the file input and renders", async () => {
    const glb = join(sharedScenes, "cornell-box-original", "CornellBox-Original.glb");
    const before = await viewer(() => window.arealightViewer.scene.id);
    await page.setInputFiles("#files", glb);
    await page.waitForFunction((old) => window.arealightViewer.scene?.id !== old, before, { timeout: 60000 });
    const scene = await viewer(() => window.arealightViewer.scene);
    assert.ok(scene.triangles > 10, `${scene.triangles} triangles`);
    assert.equal(await page.$eval("#scene", (s) => s.value), scene.id);
    await page.waitForFunction(() => window.arealightViewer.sceneFrames > 0, null, { timeout: 60000 });
    const p = await settled();
    assert.ok(spread(p) > 5, `luminance spread ${spread(p)}`);
    await shot("cornell");
  });

  test("a .gltf with its .bin and image uploads as one multipart upload", async () => {
    const dir = join(sharedScenes, "emission-strength");
    const before = await viewer(() => window.arealightViewer.scene.id);
    const uploads = [];
    page.on("request", (r) => { if (r.url().endsWith("/v1/scenes") && r.method() === "POST") uploads.push(r.headers()["content-type"]); });
    await page.setInputFiles("#files", ["14_emission_strength.gltf", "14_emission_strength.bin", "14_emission_strength.png"].map((f) => join(dir, f)));
    await page.waitForFunction((old) => window.arealightViewer.scene?.id !== old, before, { timeout: 60000 });
    assert.equal(uploads.length, 1);
    assert.match(uploads[0], /^multipart\/form-data; boundary=/);
    const scene = await viewer(() => window.arealightViewer.scene);
    assert.ok(scene.triangles > 10 && scene.lights.length > 0, JSON.stringify(scene).slice(0, 200));
    await page.waitForFunction(() => window.arealightViewer.sceneFrames > 0, null, { timeout: 60000 });
    const p = await settled();
    assert.ok(spread(p) > 5, `luminance spread ${spread(p)}`);
    await shot("gltf-multipart");
  });
});
