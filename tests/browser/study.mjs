// The study's pages in a real browser (issue 14, part 6), driven by the Rust test
// tests/suite/study/browser.rs, which runs `elum study serve` and kills it on request.
//
//   node tests/browser/study.mjs BASE_URL SHOTS_DIR [PARTICIPANTS]
//
// Thirty participants (each its own browser context, so its own cookie) go through the
// consent page and every rating page, three at a time. Participant 3 abandons halfway;
// participant 5 reloads in the middle and comes back in a new tab; participant 1 answers
// its first pages with the keyboard only, participants 0 and 2 (a phone-sized window)
// with Playwright's clicks; the others click in the page. When participant 12 is on its
// third page, the script prints `kill` and waits for `killed` on stdin (the Rust side
// SIGKILLs the server), submits that page into the void, prints `restart` and waits for
// `restarted` (the server is started again on the same port); the participant then
// reloads the study and carries on. The others go on meanwhile; any page of theirs that
// fails in the outage is tried again from `/`, as a participant would reload. Screenshots
// of the consent page and of a rating page (wide and narrow, the whole page and the view
// while the last group is clicked) go to SHOTS_DIR.
//
// The image stays in sight while rating (issue 21): whenever participants 0 (1280×860) and
// 2 (a phone, 390×844) click a group, the image's box must lie inside the view, the radio
// clicked must not be covered, and nothing may scroll sideways (scrollWidth ≤ the view's
// width); the keyboard participant (720×540, one column) goes back through the groups with
// Shift+Tab, and each focused answer must be clear of the sticky image.
//
// The last line printed is `result JSON`: every participant's cookie id, whether it
// finished, and its ratings by page number, for the Rust side to check against the export.
import { launch, failOnPageErrors } from './browser.mjs';
import { createInterface } from 'node:readline';

const [base, shots, count = '30'] = process.argv.slice(2);
const PARTICIPANTS = Number(count);
const WORKERS = 3;
const ABANDONER = 3;
const RELOADER = 5;
const KEYBOARD = 1;
const MOUSE = [0, 2];
const VICTIM = 12;
const SLOW_PAGES = 3;
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// The same ratings the Rust support code computes (support::study::ratings_of).
const ratingsOf = (who, n, categories) =>
  Array.from({ length: categories }, (_, c) => ((who * 7 + n * 3 + c * 5) % 5) + 1);

const stdin = createInterface({ input: process.stdin });
const lines = [];
let waiting = null;
stdin.on('line', (l) => (waiting ? (waiting(l), (waiting = null)) : lines.push(l)));
const nextLine = () => (lines.length ? Promise.resolve(lines.shift()) : new Promise((r) => (waiting = r)));

let finished = 0;
let killedAfter = null;
// True from the `kill` until the victim is back on its page after the restart: the planned
// outage. Only then is a failed request expected (and excused).
let down = false;
let excusedErrors = 0;
// (The pages name their icon, /favicon.svg, so chromium asks for no /favicon.ico: a 404
// is a fault.)
const expectedFailure = (text) =>
  down && /Failed to load resource: net::ERR_|ERR_CONNECTION/.test(text);
let outageErrors = 0;
let recoveries = 0;
// How often the image was checked in view as a group was clicked, and a focused answer
// checked clear of it, by viewport: the Rust side asserts they happened.
const inView = {};
let focusChecks = 0;

// The image in view, the element `selector` (a radio) not covered at its centre, and no
// sideways scrolling; throws with the boxes otherwise.
async function imageInView(page, selector, what) {
  const g = await page.evaluate((sel) => {
    const img = document.querySelector('figure img').getBoundingClientRect();
    const el = sel ? document.querySelector(sel) : document.activeElement;
    const r = el.getBoundingClientRect();
    const hit = document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2);
    return {
      img: [img.left, img.top, img.right, img.bottom].map(Math.round),
      target: [r.left, r.top, r.right, r.bottom].map(Math.round),
      covered: !(hit === el || (hit && el.closest('label')?.contains(hit))),
      view: [innerWidth, innerHeight],
      scrollWidth: document.documentElement.scrollWidth,
    };
  }, selector);
  const [w, h] = g.view;
  const [l, t, r, b] = g.img;
  const problems = [];
  if (!(r - l > 0 && b - t > 0 && l >= 0 && t >= 0 && r <= w && b <= h)) problems.push('the image is not (wholly) in view');
  if (g.covered) problems.push('the answer is covered');
  if (g.scrollWidth > w) problems.push('the page scrolls sideways');
  if (problems.length) throw new Error(`${what}: ${problems.join(', ')}: ${JSON.stringify(g)}`);
  return g;
}

async function expect(line) {
  const answer = await nextLine();
  if (answer !== line) throw new Error(`expected '${line}', got '${answer}'`);
}

// The outage, with `page` mid-study: the server is SIGKILLed, the page's answers are
// submitted into the void (the browser shows its error page), the server is started
// again, and the participant reloads the study, which sends them back to the same page.
async function outage(page, press) {
  killedAfter = finished;
  down = true;
  process.stdout.write('kill\n');
  await expect('killed');
  await submit(page, press);
  if (await where(page)) throw new Error('a page was answered while the server was down');
  process.stdout.write('restart\n');
  await expect('restarted');
  recoveries++;
  await recover(page);
  down = false;
}

// Where the page is: the page number, the total and the number of categories, or
// 'thanks', or null (an error page, or one not loaded yet). One round trip to the page.
// The thank-you page is known by its text, not its URL alone: CI once found `/thanks`
// without the text, the wait for a navigation having given up before the page was there.
async function where(page) {
  const path = new URL(page.url()).pathname;
  if (path !== '/thanks' && !path.startsWith('/page/')) return null;
  const [heading, categories, text] = await page
    .evaluate(() => [
      document.querySelector('h1#where')?.textContent,
      document.querySelectorAll('fieldset').length,
      document.querySelector('main')?.textContent ?? '',
    ])
    .catch(() => []);
  if (path === '/thanks') return text?.includes('Your answers are saved') ? 'thanks' : null;
  const m = heading && heading.match(/^Image (\d+) of (\d+)$/);
  return m ? { n: Number(m[1]), total: Number(m[2]), categories } : null;
}

// After a failed request (the server was down): go to `/` until the study answers again;
// it sends the participant on to where they are.
async function recover(page) {
  for (let i = 0; i < 150; i++) {
    try {
      await page.goto(`${base}/`, { timeout: 5000 });
      if (await where(page)) return;
    } catch {
      // still down
    }
    outageErrors++;
    await sleep(100);
  }
  throw new Error('the study did not come back');
}

// The consent page: opened and agreed to. A participant who arrives during the planned
// outage (or whose consent is sent into it) tries again, as a person would reload; outside
// the outage the first failure is a fault.
async function consent(page, own, shoot) {
  for (let i = 0; ; i++) {
    const wasDown = down;
    let opened = false;
    try {
      await page.goto(`${base}/`);
      opened = (await page.locator('input[name=consent]').count()) === 1;
    } catch (e) {
      if (!(wasDown || down) || i >= 150) throw e;
    }
    // A consent sent just before the outage, its answer lost: the study already goes on.
    if (!opened && (await where(page))) return;
    if (opened) {
      if (shoot) await page.screenshot({ path: `${shots}/study-consent.png`, fullPage: true });
      if (own) {
        await page.check('input[name=consent]');
        await submit(page);
      } else {
        await submit(page, () =>
          page.evaluate(() => {
            document.querySelector('input[name=consent]').click();
            document.querySelector('button[type=submit]').click();
          }),
        );
      }
      if (await where(page)) return;
      if (!(wasDown || down) || i >= 150) throw new Error('the consent led to no rating page');
    }
    outageErrors++;
    await sleep(100);
  }
}

async function submit(page, press = () => page.click('button[type=submit]')) {
  try {
    await Promise.all([page.waitForNavigation({ timeout: 10000 }), press()]);
  } catch {
    // The server was down: handled by the caller, which finds no page here.
  }
}

async function byKeyboard(page, ratings) {
  // Focus order: the first category's radio group comes first, then the next, then the
  // button. Space checks the focused radio; arrows move the choice within a group.
  for (const r of ratings) {
    await page.keyboard.press('Tab');
    await page.keyboard.press('Space');
    for (let k = 1; k < r; k++) await page.keyboard.press('ArrowRight');
  }
  // Back up through the groups (the page scrolls up): each focused answer clear of the
  // image stuck at the top of the one-column layout; then forward again to the button.
  for (let c = ratings.length - 2; c >= 0; c--) {
    await page.keyboard.press('Shift+Tab');
    await imageInView(page, null, `Shift+Tab to group ${c + 1}`);
    focusChecks++;
  }
  for (let c = 1; c < ratings.length; c++) await page.keyboard.press('Tab');
  await page.keyboard.press('Tab');
  const focused = await page.evaluate(() => document.activeElement?.getAttribute('type'));
  if (focused !== 'submit') throw new Error(`after the categories, focus is on ${focused}`);
  await Promise.all([page.waitForNavigation({ timeout: 10000 }), page.keyboard.press('Enter')]);
}

// The participants with a window of their own; the others share one per worker, its
// cookies cleared before each (a new participant, as in a new browser).
const OWN_WINDOW = [0, KEYBOARD, 2, ABANDONER, RELOADER];

async function participant(browser, who, shared) {
  const narrow = who === 2;
  const own = OWN_WINDOW.includes(who);
  const context = own
    ? await browser.newContext({
        viewport: narrow
          ? { width: 390, height: 844 }
          : who === 0
            ? { width: 1280, height: 860 }
            : { width: 720, height: 540 },
      })
    : shared.context;
  let page = own ? await context.newPage() : shared.page;
  if (!own) await context.clearCookies();
  const errors = own ? failOnPageErrors(page, expectedFailure) : shared.errors;
  const answers = {};
  await consent(page, own, who === 0);
  let reloaded = false;
  let shot = false;
  for (;;) {
    const at = await where(page);
    if (at === 'thanks') break;
    if (!at) {
      recoveries++;
      await recover(page);
      continue;
    }
    const { n, total, categories } = at;
    if (who === ABANDONER && n > total / 2) {
      const cookie = (await context.cookies()).find((c) => c.name === 'elum_participant');
      await context.close();
      return { who, id: cookie?.value ?? null, finished: false, answers, abandonedAt: n, errors: taken(errors) };
    }
    if (who === RELOADER && n === 5 && !reloaded) {
      reloaded = true;
      await page.reload();
      const again = await where(page);
      if (!again || again.n !== 5) throw new Error(`a reload on page 5 showed ${JSON.stringify(again)}`);
      // Come back later in a new tab of the same browser: the study continues there.
      await page.close();
      page = await context.newPage();
      await page.goto(`${base}/`);
      const back = await where(page);
      if (!back || back.n !== 5) throw new Error(`a return showed ${JSON.stringify(back)}`);
      continue;
    }
    const ratings = ratingsOf(who, n, categories);
    if (who === 0 && n === 1 && !shot) {
      shot = true;
      await page.screenshot({ path: `${shots}/study-rating.png`, fullPage: true });
    }
    if (narrow && n === 1) {
      await page.screenshot({ path: `${shots}/study-rating-narrow.png`, fullPage: true });
    }
    answers[n] = ratings;
    if (who === KEYBOARD && n <= SLOW_PAGES) {
      await byKeyboard(page, ratings);
      continue;
    }
    const inPage = () =>
      page.evaluate((rs) => {
        rs.forEach((r, c) => document.querySelector(`input[name="c${c}"][value="${r}"]`).click());
        document.querySelector('button[type=submit]').click();
      }, ratings);
    if (who === VICTIM && n === 3 && killedAfter === null) {
      await outage(page, inPage);
      continue;
    }
    if (MOUSE.includes(who) && n <= SLOW_PAGES) {
      // Playwright's own clicks, with its checks that each radio is visible and enabled;
      // the image stays in view as each group is clicked, the last one included.
      const size = narrow ? 'phone' : 'desktop';
      for (let c = 0; c < categories; c++) {
        const radio = `input[name="c${c}"][value="${ratings[c]}"]`;
        await page.check(radio);
        await imageInView(page, radio, `${size}, page ${n}, group ${c + 1}`);
        inView[size] = (inView[size] ?? 0) + 1;
      }
      if (n === 1) {
        const name = narrow ? 'study-rating-narrow-last-group.png' : 'study-rating-last-group.png';
        await page.screenshot({ path: `${shots}/${name}` });
      }
      await submit(page);
    } else {
      // The same clicks, on the radios and the button, dispatched in the page: the form is
      // validated and submitted by the browser as for a click (twice as fast on two cores).
      await submit(page, inPage);
    }
  }
  const cookie = (await context.cookies()).find((c) => c.name === 'elum_participant');
  if (own) await context.close();
  finished++;
  return { who, id: cookie?.value ?? null, finished: true, answers, errors: taken(errors) };
}

// The page errors collected so far, the collector emptied for the next participant. Requests
// refused during the outage were set aside as they came
// (`expectedFailure`); every other error, a failed load included, is a fault.
function taken(errors) {
  const real = errors.errors.splice(0);
  excusedErrors += errors.excused.splice(0).length;
  return real;
}

const started = Date.now();
const browser = await launch();
const results = [];
let next = 0;
try {
  await Promise.all(
    Array.from({ length: WORKERS }, async () => {
      const context = await browser.newContext({ viewport: { width: 720, height: 540 } });
      const page = await context.newPage();
      const shared = { context, page, errors: failOnPageErrors(page, expectedFailure) };
      while (next < PARTICIPANTS) {
        const who = next++;
        results.push(await participant(browser, who, shared));
      }
      await context.close();
    }),
  );
} finally {
  await browser.close();
  stdin.close();
}
const faults = results.flatMap((r) => r.errors.map((e) => `participant ${r.who}: ${e}`));
if (faults.length) throw new Error(faults.join('\n'));
results.sort((a, b) => a.who - b.who);
process.stdout.write(
  `result ${JSON.stringify({ ms: Date.now() - started, killedAfter, outageRetries: outageErrors, excusedErrors, recoveries, inView, focusChecks, participants: results })}\n`,
);
