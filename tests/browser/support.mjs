// Shared by the browser tests: the real arealightd on a free loopback port, Debian's Chromium
// driven headless by playwright-core (no browser download), and pixel helpers run in the page.
import { spawn, execFileSync } from "node:child_process";
import { existsSync, mkdirSync } from "node:fs";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

export const root = resolve(dirname(fileURLToPath(import.meta.url)), "..", "..");
export const build = process.env.AREALIGHT_BINARY_DIR || join(root, "build");
export const sharedScenes = process.env.AREALIGHT_SHARED_SCENES || join(root, "..", "shared", "scenes");
export const screenshots = join(build, "tests", "screenshots");
mkdirSync(screenshots, { recursive: true });

/** Starts arealightd --port 0 with `args`; resolves to {base, stop()} once it listens. */
export function startDaemon(args = []) {
  const exe = join(build, "server", "arealightd");
  const child = spawn(exe, ["--port", "0", "--quiet", ...args], { stdio: ["ignore", "pipe", "pipe"] });
  let log = "";
  child.stderr.on("data", (d) => { log = (log + d).slice(-4000); });
  return new Promise((ok, fail) => {
    const timer = setTimeout(() => fail(new Error("arealightd did not start: " + log)), 60000);
    let out = "";
    child.stdout.on("data", (d) => {
      out += d;
      const m = /listening on (http:\/\/[^\s]+:\d+)/.exec(out);
      if (m) {
        clearTimeout(timer);
        ok({
          base: m[1],
          log: () => log,
          stop: () => new Promise((done) => {
            if (child.exitCode !== null) return done(child.exitCode);
            child.once("exit", (code) => done(code));
            child.kill("SIGTERM");
          }),
        });
      }
    });
    child.once("exit", (code) => fail(new Error(`arealightd exited ${code}: ${log}`)));
  });
}

/** The system's Chromium: $CHROMIUM, else the first of chromium / chromium-browser on PATH. */
export function chromiumPath() {
  if (process.env.CHROMIUM) return process.env.CHROMIUM;
  for (const name of ["chromium", "chromium-browser"]) {
    try {
      const p = execFileSync("sh", ["-c", `command -v ${name}`], { encoding: "utf8" }).trim();
      if (p && existsSync(p)) return p;
    } catch {
      // not this one
    }
  }
  throw new Error("no chromium on PATH (scripts/setup.sh installs Debian's)");
}

export function launch() {
  return chromium.launch({
    executablePath: chromiumPath(),
    headless: true,
    // A fake camera stands in for the webcam, and no prompt asks for it.
    args: ["--no-sandbox", "--autoplay-policy=no-user-gesture-required", "--use-gl=swiftshader",
      "--disable-dev-shm-usage", "--use-fake-device-for-media-stream", "--use-fake-ui-for-media-stream"],
  });
}

/** Installed in the page: pixel statistics of the viewer's canvas, of images, of blobs. */
export const pagePixels = () => {
  window.__px = {
    read(source) {
      const w = source.naturalWidth || source.width, h = source.naturalHeight || source.height;
      const c = document.createElement("canvas");
      c.width = w;
      c.height = h;
      const g = c.getContext("2d", { willReadFrequently: true });
      g.drawImage(source, 0, 0);
      return { w, h, data: Array.from(g.getImageData(0, 0, w, h).data) };
    },
    view() {
      return this.read(document.getElementById("view"));
    },
    async blob(blob) {
      const bmp = await createImageBitmap(blob);
      const p = this.read(bmp);
      bmp.close();
      return p;
    },
  };
};

/** Mean |a - b| over RGB; Infinity when the sizes differ. */
export function meanAbsDiff(a, b) {
  if (a.w !== b.w || a.h !== b.h) return Infinity;
  let s = 0, n = 0;
  for (let i = 0; i < a.data.length; i += 4) {
    for (let c = 0; c < 3; c++) s += Math.abs(a.data[i + c] - b.data[i + c]);
    n += 3;
  }
  return s / n;
}

/** Standard deviation of the luminance: near 0 for a uniform (blank) image. */
export function spread(p) {
  const l = [];
  for (let i = 0; i < p.data.length; i += 4) l.push(0.3 * p.data[i] + 0.59 * p.data[i + 1] + 0.11 * p.data[i + 2]);
  const m = l.reduce((a, b) => a + b, 0) / l.length;
  return Math.sqrt(l.reduce((a, b) => a + (b - m) * (b - m), 0) / l.length);
}

/** Mean of (R - B) over the region x0..x1, y0..y1 given as fractions of the image. */
export function redMinusBlue(p, x0 = 0, x1 = 1, y0 = 0, y1 = 1) {
  let s = 0, n = 0;
  for (let y = Math.floor(y0 * p.h); y < Math.floor(y1 * p.h); y++) {
    for (let x = Math.floor(x0 * p.w); x < Math.floor(x1 * p.w); x++) {
      const i = (y * p.w + x) * 4;
      s += p.data[i] - p.data[i + 2];
      n++;
    }
  }
  return s / Math.max(n, 1);
}
