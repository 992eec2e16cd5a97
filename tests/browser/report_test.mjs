// Opens report.html of vical output folders in Debian's headless Chromium and checks what a reader
// sees: no console or page errors, every plot drawn (ink inside each plot's axes box, read from a
// screenshot of that box), and every number shown equal to the value in the JSON file it names
// (to the digits shown). Saves a full-page screenshot of each report.
//
// usage: node report_test.mjs --shots DIR [--chromium PATH] [--min-plots N] REPORT_DIR...
// Exit status 0 when every check passed, 1 otherwise (each failure printed).
import fs from 'node:fs';
import path from 'node:path';
import zlib from 'node:zlib';
import { chromium } from 'playwright-core';

const args = process.argv.slice(2);
let shots = null, executable = '/usr/bin/chromium', minPlots = 1;
const dirs = [];
for (let i = 0; i < args.length; ++i) {
  if (args[i] === '--shots') shots = args[++i];
  else if (args[i] === '--chromium') executable = args[++i];
  else if (args[i] === '--min-plots') minPlots = Number(args[++i]);
  else dirs.push(args[i]);
}
if (!shots || dirs.length === 0) {
  console.error('usage: node report_test.mjs --shots DIR [--chromium PATH] [--min-plots N] REPORT_DIR...');
  process.exit(2);
}
fs.mkdirSync(shots, { recursive: true });

// A PNG as RGBA rows (8-bit colour types 2 and 6, not interlaced: what Chromium writes).
function decodePng(buf) {
  let pos = 8, width = 0, height = 0, colorType = 0;
  const idat = [];
  while (pos < buf.length) {
    const len = buf.readUInt32BE(pos), type = buf.toString('ascii', pos + 4, pos + 8);
    const data = buf.subarray(pos + 8, pos + 8 + len);
    if (type === 'IHDR') {
      width = data.readUInt32BE(0), height = data.readUInt32BE(4);
      if (data[8] !== 8 || data[12] !== 0) throw new Error('unsupported PNG (bit depth or interlace)');
      colorType = data[9];
    } else if (type === 'IDAT') idat.push(data);
    pos += 12 + len;
  }
  const bpp = colorType === 6 ? 4 : colorType === 2 ? 3 : 0;
  if (!bpp) throw new Error('unsupported PNG colour type ' + colorType);
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const stride = width * bpp, out = new Uint8Array(width * height * 4);
  let prev = new Uint8Array(stride);
  for (let y = 0; y < height; ++y) {
    const filter = raw[y * (stride + 1)], line = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const cur = new Uint8Array(stride);
    for (let x = 0; x < stride; ++x) {
      const a = x >= bpp ? cur[x - bpp] : 0, b = prev[x], c = x >= bpp ? prev[x - bpp] : 0;
      let p = line[x];
      if (filter === 1) p += a;
      else if (filter === 2) p += b;
      else if (filter === 3) p += (a + b) >> 1;
      else if (filter === 4) {
        const pa = Math.abs(b - c), pb = Math.abs(a - c), pc = Math.abs(a + b - 2 * c);
        p += pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      }
      cur[x] = p & 255;
    }
    for (let x = 0; x < width; ++x)
      for (let k = 0; k < 4; ++k) out[(y * width + x) * 4 + k] = k < bpp ? cur[x * bpp + k] : 255;
    prev = cur;
  }
  return { width, height, rgba: out };
}

// Pixels clearly darker or more coloured than white, the light grid (#e4e4e4) and the bands' light
// fill: the curves, points and heat-map cells of a plot.
function inkPixels(png) {
  let ink = 0;
  for (let i = 0; i < png.width * png.height; ++i) {
    const r = png.rgba[4 * i], g = png.rgba[4 * i + 1], b = png.rgba[4 * i + 2];
    if (Math.max(255 - r, 255 - g, 255 - b) > 60) ++ink;
  }
  return ink;
}

// Half a unit in the last digit the text shows ("0.0912" -> 5e-5, "1.5e-05" -> 5e-7).
function halfUnitShown(text) {
  const m = text.trim().match(/^[-+]?(\d*)\.?(\d*)(?:e([-+]?\d+))?$/i);
  if (!m) return NaN;
  const decimals = m[2].length, exponent = m[3] ? Number(m[3]) : 0;
  return 0.5 * Math.pow(10, exponent - decimals);
}

const failures = [];
const fail = (where, what) => failures.push(`${where}: ${what}`);
const browser = await chromium.launch({ executablePath: executable, args: ['--no-sandbox', '--disable-gpu'] });
try {
  for (const dir of dirs) {
    const report = path.resolve(dir, 'report.html');
    const name = path.basename(path.resolve(dir));
    if (!fs.existsSync(report)) {
      fail(dir, 'no report.html');
      continue;
    }
    const page = await browser.newPage({ viewport: { width: 1100, height: 900 } });
    const errors = [];
    page.on('console', (m) => { if (m.type() === 'error') errors.push('console: ' + m.text()); });
    page.on('pageerror', (e) => errors.push('page error: ' + e.message));
    page.on('requestfailed', (r) => errors.push('request failed: ' + r.url()));
    page.on('request', (r) => { if (!r.url().startsWith('file://') && !r.url().startsWith('data:')) errors.push('network request: ' + r.url()); });
    await page.goto('file://' + report, { waitUntil: 'load' });
    await page.screenshot({ path: path.join(shots, name + '.png'), fullPage: true });
    for (const e of errors) fail(name, e);

    // Every plot: ink inside its axes box.
    const boxes = await page.$$eval('svg.plot', (svgs) => svgs.map((s) => {
      const area = s.querySelector('rect.plot-area');
      const r = area ? area.getBoundingClientRect() : null;
      return { name: s.getAttribute('data-plot'), box: r && { x: r.x + window.scrollX, y: r.y + window.scrollY, width: r.width, height: r.height } };
    }));
    if (boxes.length < minPlots) fail(name, `${boxes.length} plots, expected at least ${minPlots}`);
    for (const b of boxes) {
      if (!b.box || b.box.width < 50 || b.box.height < 50) {
        fail(name, `plot ${b.name}: no axes box of a visible size`);
        continue;
      }
      const clip = { x: b.box.x + 2, y: b.box.y + 2, width: b.box.width - 4, height: b.box.height - 4 };
      const png = decodePng(await page.screenshot({ clip, fullPage: true }));
      const ink = inkPixels(png);
      if (ink < Math.max(30, 0.001 * png.width * png.height)) fail(name, `plot ${b.name}: blank (${ink} ink pixels in ${png.width}x${png.height})`);
    }

    // Every number against its file.
    const numbers = await page.$$eval('span.num[data-json]', (spans) => spans.map((s) => ({
      pointer: s.getAttribute('data-json'), scale: Number(s.getAttribute('data-scale') || '1'), text: s.textContent,
      source: s.closest('[data-source]') ? s.closest('[data-source]').getAttribute('data-source') : null,
    })));
    const files = new Map();
    let checked = 0;
    for (const n of numbers) {
      if (!n.source) {
        fail(name, `number ${n.pointer} shown outside any data-source`);
        continue;
      }
      if (!files.has(n.source)) files.set(n.source, JSON.parse(fs.readFileSync(path.resolve(dir, n.source), 'utf8')));
      let v = files.get(n.source);
      for (const key of n.pointer.split('/').slice(1)) v = v == null ? undefined : v[key.replace(/~1/g, '/').replace(/~0/g, '~')];
      const where = `${n.source}${n.pointer}`;
      if (v === undefined) fail(name, `${where}: shown as ${n.text}, not in the file`);
      else if (v === null) { if (n.text !== 'n/a') fail(name, `${where}: null in the file, shown as ${n.text}`); }
      else {
        const shown = Number(n.text), expected = v * n.scale, tol = halfUnitShown(n.text);
        // The file's value rounded to the digits shown must be what is shown (1e-9 relative for the
        // binary representation of both).
        if (!(Math.abs(shown - expected) <= tol * (1 + 1e-9) + 1e-12 * Math.abs(expected)))
          fail(name, `${where}: shown ${n.text}, file ${v} (x ${n.scale} = ${expected})`);
      }
      ++checked;
    }
    if (checked === 0) fail(name, 'no numbers with a JSON source shown');
    console.log(`${name}: ${boxes.length} plots drawn, ${checked} numbers checked against their files, ` +
                `screenshot ${path.join(shots, name + '.png')}`);
    await page.close();
  }
} finally {
  await browser.close();
}
for (const f of failures) console.error('FAIL ' + f);
process.exit(failures.length ? 1 : 0);
