// Drives Debian's Chromium (headless, through playwright-core) over the page
// of `caustica view`, for tests/test_viewer.cpp, which writes the expected
// values (read from the EXR files and from `caustica compare --json`) into a
// JSON file:
//   node view_check.mjs CHECK.json
// CHECK.json: { url | serve: [caustica, args...], chromium, screenshots,
//   files: [{name, layers: [...]}], pixels: [{file, x, y, layers: {name: [r, g, b]}}],
//   compare: {a: [file, layer], b: [file, layer], region: [x0, y0, x1, y1], metrics: {...}},
//   converge_lines: {method: [[seconds, relmse], ...]} (optional) }
// Exit 0 when every check passes; each failure is printed.
import { spawn } from "node:child_process";
import http from "node:http";
import { readFileSync, mkdirSync } from "node:fs";
import { createRequire } from "node:module";
import path from "node:path";
import { fileURLToPath } from "node:url";

const require = createRequire(import.meta.url);
const { chromium } = require(path.join(path.dirname(fileURLToPath(import.meta.url)), "node_modules", "playwright-core"));

const check = JSON.parse(readFileSync(process.argv[2], "utf8"));
const failures = [];
const fail = (what) => { failures.push(what); console.log("FAIL: " + what); };
const near = (a, b, rel, abs = 0) => Math.abs(a - b) <= rel * Math.abs(b) + abs;

// The server, when the page is served: its first line names the URL.
let server = null, url = check.url;
if (check.serve) {
  server = spawn(check.serve[0], check.serve.slice(1), { stdio: ["ignore", "pipe", "inherit"] });
  url = await new Promise((resolve, reject) => {
    let text = "";
    const timer = setTimeout(() => reject(new Error("no URL from caustica view in 20 s: " + text)), 20000);
    server.stdout.on("data", (d) => {
      text += d;
      const m = text.match(/http:\/\/127\.0\.0\.1:\d+\//);
      if (m) { clearTimeout(timer); resolve(m[0]); }
    });
    server.on("exit", (code) => reject(new Error("caustica view exited with " + code + ": " + text)));
  });
}

// The server answers only requests addressed to itself (no DNS rebinding).
if (server) {
  const u = new URL(url);
  const status = (host) => new Promise((resolve) => {
    const req = http.request({ host: u.hostname, port: u.port, path: "/manifest.json", headers: { Host: host } },
                             (res) => { res.resume(); resolve(res.statusCode); });
    req.on("error", (e) => resolve("error " + e.message));
    req.end();
  });
  const own = await status(u.host), foreign = await status("attacker.example:" + u.port);
  if (own !== 200) fail("manifest.json with the server's own Host: HTTP " + own);
  if (foreign !== 403) fail("manifest.json with a foreign Host: HTTP " + foreign + ", not 403");
}

const browser = await chromium.launch({ executablePath: check.chromium, args: ["--no-sandbox"] });
try {
  const page = await browser.newPage({ viewport: { width: 1400, height: 820 } });
  page.on("pageerror", (e) => fail("page error: " + e.message));
  await page.goto(url);
  await page.waitForFunction(() => document.body.dataset.ready === "1" || document.body.dataset.error, null, { timeout: 30000 });
  const error = await page.evaluate(() => document.body.dataset.error || "");
  if (error) throw new Error("the page failed: " + error);
  if (check.screenshots) mkdirSync(check.screenshots, { recursive: true });
  const shot = async (name) => { if (check.screenshots) await page.screenshot({ path: path.join(check.screenshots, check.name + "-" + name + ".png") }); };

  // 1. The layer list: every layer of every file, in the file's order.
  const listed = await page.evaluate(() => {
    const out = [];
    document.querySelectorAll("#layers .layer").forEach((el) => {
      const f = Number(el.dataset.file);
      (out[f] = out[f] || []).push(el.querySelector("span").textContent);
    });
    return out;
  });
  check.files.forEach((f, i) => {
    if (JSON.stringify(listed[i]) !== JSON.stringify(f.layers)) fail(f.name + ": layers listed " + JSON.stringify(listed[i]) + ", the EXR has " + JSON.stringify(f.layers));
  });
  await shot("a");

  // 2. The pixel inspector, under the mouse: every layer's linear values.
  for (const p of check.pixels) {
    await page.evaluate((f) => window.caustica.select("a", f, 0), p.file);
    const at = await page.evaluate(([x, y]) => {
      const s = window.caustica.state, r = document.getElementById("canvas").getBoundingClientRect();
      return [r.left + s.ox + (x + 0.5) * s.scale, r.top + s.oy + (y + 0.5) * s.scale];
    }, [p.x, p.y]);
    await page.mouse.move(at[0], at[1]);
    await page.waitForFunction(([f, x, y]) => document.getElementById("pixelLabel").textContent === "pixel (" + x + ", " + y + ")" &&
      document.querySelectorAll("#pixel tr[data-file='" + f + "']").length > 0, [p.file, p.x, p.y], { timeout: 10000 });
    const shown = await page.evaluate((f) => {
      const out = {};
      document.querySelectorAll("#pixel tr[data-file='" + f + "']").forEach((tr) => {
        out[tr.dataset.layer] = [...tr.querySelectorAll("td")].slice(1).map((td) => Number(td.textContent));
      });
      return out;
    }, p.file);
    for (const [layer, rgb] of Object.entries(p.layers)) {
      const got = shown[layer];
      if (!got) { fail("pixel (" + p.x + ", " + p.y + "): layer " + layer + " not in the inspector"); continue; }
      // Five significant digits are shown: within half-float precision.
      rgb.forEach((v, c) => { if (!near(got[c], v, 1e-3, 1e-6)) fail("pixel (" + p.x + ", " + p.y + ") " + layer + "[" + c + "]: shown " + got[c] + ", the EXR has " + v); });
    }
  }
  await shot("inspector");

  // 3. Flipping to B (space held) changes the canvas, and releasing it restores A.
  await page.evaluate(([fa, fb]) => { window.caustica.select("b", fb, 0); return window.caustica.select("a", fa, 0); }, [check.compare.a[0], check.compare.b[0]]);
  const canvasHash = () => page.evaluate(() => {
    const d = document.getElementById("canvas").getContext("2d").getImageData(0, 0, 1400, 820).data;
    let h = 0;
    for (let i = 0; i < d.length; i += 7) h = (h * 31 + d[i]) >>> 0;
    return h;
  });
  await page.mouse.move(5, 5);
  const before = await canvasHash();
  await page.keyboard.down(" ");
  await page.waitForTimeout(300);
  const flipped = await canvasHash();
  await shot("flipped");
  await page.keyboard.up(" ");
  await page.waitForTimeout(300);
  const after = await canvasHash();
  if (flipped === before) fail("holding space did not change the canvas");
  if (after !== before) fail("releasing space did not bring A back");

  // 4. The error numbers for a region equal caustica compare --json's.
  const c = check.compare;
  await page.evaluate(([a, b]) => { window.caustica.select("a", a[0], a[1]); return window.caustica.select("b", b[0], b[1]); }, [c.a, c.b]);
  const m = await page.evaluate((r) => window.caustica.setRegion(r[0], r[1], r[2], r[3]), c.region);
  if (!m) fail("no numbers for the region");
  else {
    for (const k of ["rmse", "relmse", "mae", "mean_ratio", "ssim", "pixels"]) {
      if (!near(m[k], c.metrics[k], 1e-9, 1e-15)) fail(k + ": the page says " + m[k] + ", caustica compare " + c.metrics[k]);
    }
    // The table shows them too.
    const cell = await page.evaluate(() => document.querySelector("#metrics td[data-metric='relmse']")?.textContent);
    if (!cell || !near(Number(cell), c.metrics.relmse, 1e-5)) fail("the relmse cell shows " + cell);
  }
  for (const mode of ["split", "diff", "relerr"]) {
    await page.evaluate((md) => window.caustica.setMode(md), mode);
    await page.waitForTimeout(200);
    await shot(mode);
  }
  // A region drawn with shift-drag becomes the region of the numbers.
  await page.evaluate(() => window.caustica.setMode("a"));
  const corner = (x, y) => page.evaluate(([x, y]) => {
    const s = window.caustica.state, r = document.getElementById("canvas").getBoundingClientRect();
    return [r.left + s.ox + x * s.scale, r.top + s.oy + y * s.scale];
  }, [x, y]);
  const p0 = await corner(c.region[0] + 0.2, c.region[1] + 0.2), p1 = await corner(c.region[2] - 0.2, c.region[3] - 0.2);
  await page.keyboard.down("Shift");
  await page.mouse.move(p0[0], p0[1]);
  await page.mouse.down();
  await page.mouse.move(p1[0], p1[1], { steps: 5 });
  await page.mouse.up();
  await page.keyboard.up("Shift");
  await page.waitForTimeout(400);
  const drawn = await page.evaluate(() => window.caustica.lastMetrics);
  if (!drawn || JSON.stringify(drawn.region) !== JSON.stringify(c.region)) fail("the drawn region is " + JSON.stringify(drawn && drawn.region) + ", not " + JSON.stringify(c.region));
  else if (!near(drawn.relmse, c.metrics.relmse, 1e-9)) fail("the drawn region's relmse is " + drawn.relmse);
  await shot("region");

  // 5. The split line is grabbed where it is drawn: dragging it moves the
  // split, not the image (its grab zone was off by up to half a column).
  await page.evaluate(() => window.caustica.setMode("split"));
  await page.waitForTimeout(200);
  const line = await page.evaluate(() => {
    const s = window.caustica.state, r = document.getElementById("canvas").getBoundingClientRect();
    return { x: r.left + s.ox + Math.round(s.split * window.caustica.files[s.a.file].width) * s.scale + 0.5, y: r.top + s.oy + 10,
             split: s.split, ox: s.ox };
  });
  await page.mouse.move(line.x, line.y);
  await page.mouse.down();
  await page.mouse.move(line.x - 40, line.y, { steps: 4 });
  await page.mouse.up();
  const moved = await page.evaluate(() => ({ split: window.caustica.state.split, ox: window.caustica.state.ox }));
  if (!(moved.split < line.split)) fail("dragging the split line left it at " + moved.split + " (was " + line.split + ")");
  if (moved.ox !== line.ox) fail("dragging the split line panned the image");
  await page.evaluate(() => window.caustica.setMode("a"));
  // The keys work after the exposure slider is set with the mouse (it
  // kept the focus); set with the keyboard, its arrows go on setting it.
  // (A pointer's setting as the browser delivers it: pointerdown, then
  // change; headless clicks on the range input do not reach it.)
  const setByPointer = (value) => page.evaluate((v) => {
    const el = document.getElementById("exposure");
    el.focus();
    el.dispatchEvent(new PointerEvent("pointerdown", { bubbles: true }));
    el.value = String(v);
    el.dispatchEvent(new Event("input", { bubbles: true }));
    el.dispatchEvent(new Event("change", { bubbles: true }));
  }, value);
  await page.locator("#exposure").focus();
  const unstepped = Number(await page.locator("#exposureNum").inputValue());
  await page.keyboard.press("ArrowRight");
  await page.keyboard.press("ArrowRight");
  await page.waitForTimeout(100);
  const stepped = Number(await page.locator("#exposureNum").inputValue());
  if (!near(stepped, unstepped + 0.2, 1e-9)) fail("two arrows on the slider: exposure " + stepped + ", not " + (unstepped + 0.2));
  await setByPointer(1.5);
  await page.waitForTimeout(100);
  const set = Number(await page.locator("#exposureNum").inputValue());
  await page.keyboard.press("+");
  await page.waitForTimeout(100);
  const raised = Number(await page.locator("#exposureNum").inputValue());
  if (!near(raised, set + 0.5, 1e-9)) fail("+ after the slider: exposure " + raised + ", not " + (set + 0.5));

  // 6. Statistics beside each render.
  const stats = await page.evaluate(() => document.getElementById("stats").textContent);
  for (const word of check.stats_words || []) if (!stats.includes(word)) fail("the statistics do not show " + word);

  // 7. A converge folder's chart: each method's line through the medians of
  // its repeats at each requested time, in time order.
  if (check.converge_lines) {
    const lines = await page.evaluate(() => window.caustica.convergeLines || null);
    if (!lines) fail("no converge chart");
    for (const [method, want] of Object.entries(check.converge_lines)) {
      const got = (lines || {})[method] || [];
      if (got.length !== want.length) { fail("converge " + method + ": " + got.length + " line points, not " + want.length); continue; }
      want.forEach(([t, e], i) => {
        if (!near(got[i].t, t, 1e-9) || !near(got[i].e, e, 1e-9)) fail("converge " + method + " point " + i + ": (" + got[i].t + ", " + got[i].e + "), not (" + t + ", " + e + ")");
      });
    }
    await shot("converge");
  }
} catch (e) {
  fail(String(e && e.stack || e));
} finally {
  await browser.close();
  if (server) {
    // Ctrl-C stops the server, with status 0, within a few seconds.
    const exited = new Promise((resolve) => server.on("exit", (code, signal) => resolve({ code, signal })));
    server.kill("SIGINT");
    const end = await Promise.race([exited, new Promise((resolve) => setTimeout(() => resolve(null), 5000))]);
    if (!end) { fail("caustica view did not stop within 5 s of SIGINT"); server.kill("SIGKILL"); }
    else if (end.code !== 0) fail("caustica view ended with " + JSON.stringify(end) + " after SIGINT");
  }
}
console.log(failures.length === 0 ? "view_check: all checks passed" : "view_check: " + failures.length + " failures");
process.exit(failures.length === 0 ? 0 : 1);
