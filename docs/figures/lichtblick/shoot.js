// Opens the vantage recording in a locally built Lichtblick (headless Chromium, software WebGL)
// and saves screenshots + everything Lichtblick reports about the file.
// Usage: node shoot.js [outDir]   (needs `python3 serve.py serve 8080` running; see README.txt)
const { chromium } = require("playwright-core");
const fs = require("fs");
const path = require("path");

const OUT = process.argv[2] || "/tmp/lichtblick-work/shots";
const BASE = "http://127.0.0.1:8080/";
// recording starts at 1797570403.088977432; +53.9 s = episode 8 after its grasp was chosen, during execution
const TIME = process.env.LB_TIME || "1797570457.000000000";
// The raw-cloud pictures: LB_LAYOUT=vantage-layout-raw.json LB_OVERVIEW=lichtblick-raw.png
// LB_PLOT=lichtblick-stages.png LB_PLOT_TITLE="each stage per cycle".
const LAYOUT = process.env.LB_LAYOUT || "vantage-layout.json";
const OVERVIEW = process.env.LB_OVERVIEW || "lichtblick-3d.png";
const PLOT = process.env.LB_PLOT || "lichtblick-plot.png";
const PLOT_TITLE = process.env.LB_PLOT_TITLE || "/arm/joints positions";
const FLAGS = ["--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist", "--no-sandbox"];
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

(async () => {
  fs.mkdirSync(OUT, { recursive: true });
  const browser = await chromium.launch({ executablePath: "/usr/bin/chromium", headless: true, args: FLAGS });
  console.log("chromium", browser.version());
  const ctx = await browser.newContext({ viewport: { width: 1280, height: 800 }, deviceScaleFactor: 1 });
  const page = await ctx.newPage();
  const logs = [];
  page.on("console", (m) => logs.push(`[console.${m.type()}] ${m.text()}`));
  page.on("pageerror", (e) => logs.push(`[pageerror] ${e.message}`));
  page.on("requestfailed", (r) => logs.push(`[requestfailed] ${r.url()} ${r.failure()?.errorText}`));
  page.on("response", (r) => { if (r.status() >= 400) logs.push(`[http ${r.status()}] ${r.url()}`); });

  const url = `${BASE}?ds=remote-file&ds.url=${encodeURIComponent(BASE + "recording.mcap")}` +
    `&layoutUrl=${encodeURIComponent(BASE + LAYOUT)}&time=${TIME}`;
  console.log("open", url);
  await page.goto(url);
  await page.waitForSelector("canvas", { timeout: 60000 });
  await sleep(Number(process.env.LB_WAIT || 20000)); // let the file load, the seek apply, and the plot backfill
  const info = {};
  info.webgl = await page.evaluate(() => {
    const gl = document.createElement("canvas").getContext("webgl2");
    if (!gl) return "no webgl2";
    const ext = gl.getExtension("WEBGL_debug_renderer_info");
    return ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
  });
  info.playbackTime = await page.locator('[data-testid="PlaybackTime-text"] input, [data-testid="PlaybackTime-text"]').first().evaluate((e) => e.value ?? e.innerText).catch(() => "?");

  // 1) Overview with the left sidebar hidden: 3D + plot + raw messages + log
  const left = page.locator('[data-testid="left-sidebar-button"]');
  if ((await left.getAttribute("aria-label")) === "Hide left sidebar") { await left.click(); await sleep(1500); }
  await page.mouse.move(900, 795); await sleep(1000); // no tooltip in the picture
  await page.screenshot({ path: path.join(OUT, OVERVIEW) });

  // 2) Plot panel maximised (its toolbar's "fullscreen" button), then back
  const plot = page.locator(".mosaic-window", { hasText: PLOT_TITLE }).first();
  await plot.hover(); await plot.locator('button[title="fullscreen"]').click(); await sleep(2500);
  await page.mouse.move(900, 795); await sleep(800);
  await page.screenshot({ path: path.join(OUT, PLOT) });
  await page.keyboard.press("Escape"); await sleep(1500);
  if (await page.locator('button[title="Exit fullscreen"]').count()) { await page.locator('button[title="Exit fullscreen"]').first().click(); await sleep(1500); }

  // 3) Alerts tab in the left sidebar (what Lichtblick reports about the file)
  await left.click(); await sleep(1000);
  await page.getByRole("tab", { name: /Alerts/ }).first().click();
  await sleep(1500);
  // expand every alert accordion so the details are visible
  info.alerts = await page.locator(".MuiAccordion-root").allInnerTexts().catch(() => []);
  await page.screenshot({ path: path.join(OUT, "lichtblick-alerts.png") });

  // 4) Topics tab (schema names per topic)
  await page.getByRole("tab", { name: /Topics/ }).first().click();
  await sleep(1000);
  info.topics = await page.evaluate(() => document.body.innerText.split("Layouts")[1]?.split("/arm/joints positions")[0] ?? "");
  await page.getByPlaceholder(/Filter by topic/).fill("vantage"); await sleep(4000);
  await page.mouse.move(900, 795); await sleep(500);
  await page.screenshot({ path: path.join(OUT, "topics-filtered.png") }); // note: Lichtblick shows other rows' Hz/count when filtered
  info.topicsFiltered = await page.evaluate(() => document.body.innerText.split("Layouts")[1]?.split("/arm/joints positions")[0] ?? "");
  await page.getByPlaceholder(/Filter by topic/).fill(""); await sleep(1500);
  await page.mouse.move(160, 400); await page.mouse.wheel(0, 2000); await sleep(1500); // scroll the topic list to its end
  await page.mouse.move(900, 795); await sleep(500);
  await page.screenshot({ path: path.join(OUT, "lichtblick-topics.png") });

  // 5) Per-panel logs ("Show logs (N)" buttons in panel toolbars)
  info.panelLogs = [];
  const logButtons = page.locator('button[title^="Show logs ("]');
  for (let i = 0; i < (await logButtons.count()); i++) {
    const b = logButtons.nth(i);
    const title = await b.getAttribute("title");
    await b.click(); await sleep(1000);
    const txt = await page.evaluate(() => { const t = document.body.innerText; const i = t.indexOf("Logs ("); return i < 0 ? "" : t.slice(i, i + 3000); });
    info.panelLogs.push({ title, text: txt });
    await page.screenshot({ path: path.join(OUT, `panel-logs-${i}.png`) });
    await page.keyboard.press("Escape"); await sleep(500);
  }

  fs.writeFileSync(path.join(OUT, "info.json"), JSON.stringify(info, null, 2));
  fs.writeFileSync(path.join(OUT, "console.log"), logs.join("\n") + "\n");
  fs.writeFileSync(path.join(OUT, "page.html"), await page.content());
  console.log(JSON.stringify(info, null, 2));
  await browser.close();
})().catch((e) => { console.error(e); process.exit(1); });
