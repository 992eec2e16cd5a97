// A screenshot of part of a report for the README: the 1100-px wide page from the element that
// `selector` finds (default: the top), `height` px tall.
// usage: node screenshot.mjs REPORT.html OUT.png [SELECTOR] [HEIGHT]
import { chromium } from 'playwright-core';

const [file, out, selector, height = '900'] = process.argv.slice(2);
const browser = await chromium.launch({ executablePath: '/usr/bin/chromium', args: ['--no-sandbox', '--disable-gpu'] });
const page = await browser.newPage({ viewport: { width: 1100, height: 900 } });
await page.goto('file://' + file, { waitUntil: 'load' });
let y = 0;
if (selector) y = await page.$eval(selector, (e) => e.getBoundingClientRect().top + window.scrollY - 10);
await page.screenshot({ path: out, fullPage: true, clip: { x: 0, y, width: 1100, height: Number(height) } });
await browser.close();
