// web/arealight.js in a real headless Chromium against an arealightd that wants a token: the
// client's calls, and its stream iterator reading frames through fetch with an Authorization header.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { after, before, describe, test } from "node:test";
import { launch, pagePixels, sharedScenes, spread, startDaemon } from "./support.mjs";

const token = "browser-test-token";
let daemon, browser, page;

describe("client module", () => {
  before(async () => {
    daemon = await startDaemon(["--token", token]);
    browser = await launch();
    page = await browser.newPage();
    page.on("pageerror", (e) => console.error("page error:", e.message));
    await page.addInitScript(pagePixels);
    // A blank page of the daemon's origin: the viewer is not needed to use the module.
    await page.route(`${daemon.base}/blank`, (r) => r.fulfill({ contentType: "text/html", body: "<!doctype html><title>blank</title>" }));
    await page.goto(`${daemon.base}/blank`);
  });

  after(async () => {
    if (browser) await browser.close();
    if (daemon) assert.equal(await daemon.stop(), 0);
  });

  test("a path stream is an async iterator of frames with timings", async () => {
    const got = await page.evaluate(async (token) => {
      const { Arealight } = await import("/web/arealight.js");
      const al = new Arealight({ token });
      const path = await al.createPath("demo", {
        keyframes: [{ time: 0, eye: [-0.5, 1, 3.2], target: [0, 0.9, 0] },
          { time: 1, eye: [0.5, 1, 3.2], target: [0, 0.9, 0] }],
      });
      const frames = [];
      for await (const f of al.streamPath("demo", path.id, { fps: 3, size: "48x32", vpls: 16 })) {
        const px = window.__px.read(f.image);
        frames.push({ index: f.index, sceneTime: f.sceneTime, w: f.image.width, h: f.image.height,
          stages: f.timings.map((t) => t.name), ms: f.timings.map((t) => t.ms), quality: f.quality,
          isBitmap: f.image instanceof ImageBitmap, px });
      }
      return frames;
    }, token);
    assert.equal(got.length, 4);
    got.forEach((f, i) => {
      assert.equal(f.index, i);
      assert.ok(Math.abs(f.sceneTime - i / 3) < 1e-4, `time ${f.sceneTime}`);
      assert.equal(f.isBitmap, true);
      assert.deepEqual([f.w, f.h], [48, 32]);
      assert.ok(f.stages.includes("gbuffer") && f.stages.includes("gather"), f.stages.join());
      assert.ok(f.ms.every((ms) => Number.isFinite(ms) && ms >= 0), f.ms.join());
      assert.deepEqual(f.quality, { step: 1, steps: 1 });
      assert.ok(spread(f.px) > 2, "a frame with an image in it");
    });
  });

  test("a session stream follows camera updates and says its quality step", async () => {
    const got = await page.evaluate(async (token) => {
      const { Arealight } = await import("/web/arealight.js");
      const al = new Arealight({ token });
      // animate: false holds the demo's moving box, so only the camera update restarts the steps.
      const s = await al.createSession("demo", { width: 32, height: 32, interactive_vpls: 4, settings: { vpls: 16 }, animate: false });
      const seen = [];
      let moved = false;
      for await (const f of al.streamSession("demo", s.id, { max_frames: 4 })) {
        seen.push(f.quality);
        if (seen.length === 2 && !moved) {
          moved = true;
          await al.updateSession("demo", s.id, { eye: [0.6, 1.2, 2.8], target: [0, 0.9, 0] });
        }
      }
      await al.deleteSession("demo", s.id);
      return seen;
    }, token);
    assert.deepEqual(got, [{ step: 1, steps: 2 }, { step: 2, steps: 2 }, { step: 1, steps: 2 },
      { step: 2, steps: 2 }]);
  });

  test("nodes list with their transforms and a placed node renders elsewhere", async () => {
    const got = await page.evaluate(async (token) => {
      const { Arealight, ArealightError } = await import("/web/arealight.js");
      const al = new Arealight({ token });
      const box = (await al.listNodes("demo")).find((n) => n.name === "moving_box");
      const frame = async () => new Uint8Array(await (await al.render("demo",
        { width: 32, height: 32, settings: { vpls: 16 }, format: "png" })).blob.arrayBuffer());
      const before = await frame();
      const placed = await al.placeNode("demo", "moving_box", { translation: [0, 0, 0.6], scale: [3, 3, 3] });
      const after = await frame();
      const reset = await al.placeNode("demo", box.index, { reset: true });
      let field = null;
      try {
        await al.placeNode("demo", "moving_box", { scale: [1, 1] });
      } catch (e) {
        field = e instanceof ArealightError ? e.field : String(e);
      }
      const same = before.length === after.length && before.every((v, i) => v === after[i]);
      return { animated: box.animated, placed: placed.placed, z: Math.abs(placed.translation[2] - 0.6) < 1e-6,
        same, reset: reset.placed, field };
    }, token);
    assert.deepEqual(got, { animated: true, placed: true, z: true, same: false, reset: false,
      field: "scale" });
  });

  test("scenes upload, list and delete; lights take textures; errors name the field", async () => {
    const glb = readFileSync(join(sharedScenes, "cornell-box-original", "CornellBox-Original.glb")).toString("base64");
    const got = await page.evaluate(async ({ token, glb }) => {
      const { Arealight, ArealightError } = await import("/web/arealight.js");
      const al = new Arealight({ token });
      const bytes = Uint8Array.from(atob(glb), (c) => c.charCodeAt(0));
      const scene = await al.uploadScene(new File([bytes], "cornell.glb"), { id: "cornell" });
      const listed = (await al.listScenes()).map((s) => s.id).sort();
      const lights = await al.listLights("demo");
      const c = document.createElement("canvas");
      c.width = c.height = 16;
      const g = c.getContext("2d");
      g.fillStyle = "#00ff00";
      g.fillRect(0, 0, 16, 16);
      const png = await new Promise((r) => c.toBlob(r, "image/png"));
      const lit = await al.setLightTexture("demo", "screen", png);
      const { blob, timings } = await al.render("demo", { width: 32, height: 32, format: "png" });
      await al.deleteScene("cornell");
      const after = (await al.listScenes()).map((s) => s.id);
      let error = null;
      try {
        await al.render("demo", { width: 32, settings: { vpls: -3 } });
      } catch (e) {
        error = { isError: e instanceof ArealightError, status: e.status, field: e.field };
      }
      let unauth = null;
      try {
        await new Arealight({}).listScenes();
      } catch (e) {
        unauth = e.status;
      }
      return { id: scene.id, warnings: Array.isArray(scene.warnings), listed, lights: lights.length,
        texture: lit.texture && lit.texture.width, type: blob.type, stages: timings.length, after, error, unauth };
    }, { token, glb });
    assert.equal(got.id, "cornell");
    assert.equal(got.warnings, true);
    assert.deepEqual(got.listed, ["cornell", "demo"]);
    assert.ok(got.lights >= 1);
    assert.equal(got.texture, 16);
    assert.equal(got.type, "image/png");
    assert.ok(got.stages > 3);
    assert.deepEqual(got.after, ["demo"]);
    assert.deepEqual(got.error, { isError: true, status: 400, field: "settings.vpls" });
    assert.equal(got.unauth, 401);
  });
});
