// boresim web page: plain JavaScript (ES2020) over the /v1/ API. Nothing here computes physics; it converts the
// units people use at the machine (mm, µm, Hz, %, N/mm², rpm) to the API's SI units and back, and shows results.
'use strict';

// ---------------------------------------------------------------- small helpers
const $ = (sel, root = document) => root.querySelector(sel);
const $$ = (sel, root = document) => Array.from(root.querySelectorAll(sel));
const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));
const PROPS = new Set(['value', 'checked', 'hidden', 'disabled', 'selected', 'htmlFor']);

/** Creates an element: el('td', {class: 'num', text: '3'}), el('ul', {}, child, [children]…). */
function el(tag, props = {}, ...kids) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(props)) {
    if (v === null || v === undefined || v === false) continue;
    if (k === 'class') e.className = v;
    else if (k === 'text') e.textContent = v;
    else if (k === 'dataset') Object.assign(e.dataset, v);
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (PROPS.has(k)) e[k] = v;
    else e.setAttribute(k, v === true ? '' : String(v));
  }
  e.append(...kids.flat().filter((c) => c !== null && c !== undefined && c !== false));
  return e;
}

const formatters = new Map();
/** A number with `digits` significant digits, '—' when missing. */
function fmt(x, digits = 4) {
  if (typeof x !== 'number' || !Number.isFinite(x)) return '—';
  if (!formatters.has(digits)) formatters.set(digits, new Intl.NumberFormat('en-US', { maximumSignificantDigits: digits }));
  return formatters.get(digits).format(x);
}
const um = (m) => fmt(m * 1e6);              // m → µm
const mm = (m) => fmt(m * 1e3);              // m → mm
const pct = (f, d = 3) => fmt(f * 100, d);   // fraction → %
const nPerUm = (nm) => fmt(nm * 1e-6);       // N/m → N/µm
const clean = (x) => Number(x.toPrecision(15)); // 112 * 1e-3 → 0.112, not 0.11200000000000002

function when(iso) {
  if (!iso) return '—';
  const d = new Date(iso);
  return d.toDateString() === new Date().toDateString() ? d.toLocaleTimeString() : d.toLocaleString();
}

/** A table of [label, value] pairs (value: text or a node), `perRow` pairs side by side. */
function kvTable(pairs, perRow = 1) {
  const cells = pairs.filter(Boolean).map(([k, v]) => [el('th', { scope: 'row', text: k }), el('td', {}, v)]);
  const rows = [];
  for (let i = 0; i < cells.length; i += perRow) rows.push(el('tr', {}, cells.slice(i, i + perRow).flat()));
  return el('table', { class: 'kv' }, el('tbody', {}, rows));
}

const numeric = (c) => typeof c === 'string' && /^[-+]?[\d,.]+(e[-+]?\d+)?( \(.*\))?$|^—$/.test(c);

/** Table rows of cells (text or nodes); numbers are right-aligned. */
const tableRows = (rows) => rows.map((r) => el('tr', {}, r.map((c) => el('td', { class: numeric(c) ? 'num' : null }, c))));

/** A data table: headers and rows of cells. */
function dataTable(headers, rows) {
  return el('table', { class: 'data' },
    el('thead', {}, el('tr', {}, headers.map((h) => el('th', { scope: 'col', text: h })))),
    el('tbody', {}, tableRows(rows)));
}

/** A closed <details> holding a long table. */
const more = (title, node) => el('details', { class: 'more' }, el('summary', { text: title }), node);

/** A <progress class="progress"> whose data-progress is the fraction done (what the browser test reads). */
function progressBar(fraction) {
  const bar = el('progress', { class: 'progress', max: '1' });
  setProgress(bar, fraction);
  return bar;
}
function setProgress(bar, fraction) {
  const f = Math.max(0, Math.min(1, Number(fraction) || 0));
  bar.value = f;
  bar.dataset.progress = String(f);
}

// ---------------------------------------------------------------- the API
const KEY_STORE = 'boresim.apiKey';
const apiKey = () => localStorage.getItem(KEY_STORE) || '';

class ApiError extends Error {
  constructor(status, problem) {
    super(problem.detail || problem.title || `HTTP ${status}`);
    this.status = status;
    this.problem = problem;
  }
}

/**
 * Calls the server. `json` is sent as JSON, `body` as is (a FormData or a string of JSON); `as` picks the
 * answer's reading: 'json' (default), 'text' or 'blob'. Non-2xx answers throw an ApiError carrying the problem
 * document. The API key goes on every /v1/ request.
 */
async function api(path, { method = 'GET', json, body, as = 'json' } = {}) {
  const headers = {};
  const key = apiKey();
  if (key && path.startsWith('/v1/')) headers.Authorization = `Bearer ${key}`;
  if (json !== undefined) body = JSON.stringify(json);
  if (typeof body === 'string') headers['Content-Type'] = 'application/json';
  let resp;
  try {
    resp = await fetch(path, { method, headers, body });
  } catch (e) {
    throw new ApiError(0, { title: 'Network error', detail: `the server cannot be reached (${e.message})` });
  }
  if (!resp.ok) {
    const text = await resp.text();
    let problem;
    try { problem = JSON.parse(text); } catch (_) { problem = { title: `HTTP ${resp.status}`, detail: text || resp.statusText }; }
    throw new ApiError(resp.status, problem);
  }
  const data = as === 'text' ? await resp.text() : as === 'blob' ? await resp.blob() : await resp.json();
  return { status: resp.status, headers: resp.headers, data };
}

/** Shows a problem (an ApiError or any Error) in `box`, marking the inputs of `form` whose data-pointer it names. */
function showProblem(box, err, form) {
  clearProblem(box, form);
  const p = err.problem || { detail: String(err.message || err) };
  box.append(el('p', { class: 'detail', text: p.detail || p.title || 'Request failed' }));
  const errors = p.errors || [];
  if (errors.length) box.append(fieldErrors(errors));
  if (form) {
    for (const e of errors) {
      if (typeof e.pointer !== 'string') continue;
      // "missing field `x`" at /bar names /bar/x
      const missing = /missing field `(\w+)`/.exec(e.reason);
      const target = missing ? `${e.pointer}/${missing[1]}` : e.pointer;
      for (const input of $$('[data-pointer]', form)) {
        const ptr = input.dataset.pointer;
        if (target === ptr || target.startsWith(`${ptr}/`)) {
          input.setAttribute('aria-invalid', 'true');
          input.title = e.reason;
        }
      }
    }
  }
  box.hidden = false;
}
/** The list of a problem's field errors: pointer (or parameter) and reason. */
function fieldErrors(errors) {
  return el('ul', { class: 'field-errors' }, errors.map((e) => {
    const where = e.pointer !== undefined && e.pointer !== null ? (e.pointer || '(the whole document)') : (e.parameter || '');
    return el('li', {}, el('code', { text: where }), ` ${e.reason}`);
  }));
}

function clearProblem(box, form) {
  box.replaceChildren();
  box.hidden = true;
  if (form) for (const i of $$('[aria-invalid]', form)) { i.removeAttribute('aria-invalid'); i.removeAttribute('title'); }
}

/** Turns server SVG text into an object URL for an <img> (never inserted as markup). */
const svgUrl = (text) => URL.createObjectURL(new Blob([text], { type: 'image/svg+xml' }));

/** Downloads a /v1/ resource with the auth header: fetch → blob → a temporary <a download>. */
async function download(url, filename) {
  const { data } = await api(url, { as: 'blob' });
  const href = URL.createObjectURL(data);
  const a = el('a', { href, download: filename || 'download' });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(href), 10000);
}

// ---------------------------------------------------------------- form reading
/** The SI value of a number input (its value × data-scale), or null when empty. */
function num(idOrInput) {
  const input = typeof idOrInput === 'string' ? document.getElementById(idOrInput) : idOrInput;
  const raw = input.value.trim();
  return raw === '' ? null : clean(Number(raw) * Number(input.dataset.scale || 1));
}

/** Puts the SI values of the visible, enabled number inputs under `root` at their data-pointer paths in `doc`. */
function collect(root, doc) {
  for (const input of $$('input[type=number][data-pointer]', root)) {
    if (input.hidden || input.disabled) continue;
    const v = num(input);
    if (v === null) continue;
    const keys = input.dataset.pointer.split('/').slice(1);
    let o = doc;
    keys.forEach((k, i) => {
      if (i === keys.length - 1) o[k] = v;
      else o = o[k] ??= /^\d+$/.test(keys[i + 1]) ? [] : {};
    });
  }
  return doc;
}

/** Sets `obj[key] = value` unless the value is null. */
function put(obj, key, value) {
  if (value !== null && value !== undefined) obj[key] = value;
  return obj;
}

// ================================================================ Safe depth
let sdPlotUrl = null;

function sdModeRow(f = '', k = '', z = '', dir = '0') {
  const i = $('#sd-modes-table tbody').children.length;
  const cell = (name, value, scale, label) => el('td', {}, el('input', {
    type: 'number', step: 'any', value, class: name, 'aria-label': `mode ${i + 1} ${label}`, dataset: { scale },
  }));
  const row = el('tr', {},
    cell('m-f', f, '1', 'natural frequency in Hz'), cell('m-k', k, '1e6', 'stiffness in N/µm'),
    cell('m-z', z, '1e-2', 'damping ratio in %'), cell('m-dir', dir, '1', 'direction in degrees'),
    el('td', {}, el('button', { type: 'button', class: 'small remove', 'aria-label': `remove mode ${i + 1}`, text: '×',
      onclick: () => { row.remove(); sdRenumberModes(); } })));
  $('#sd-modes-table tbody').append(row);
  sdRenumberModes();
}
function sdRenumberModes() {
  $$('#sd-modes-table tbody tr').forEach((row, i) => {
    for (const [cls, key] of [['m-f', 'natural_frequency_hz'], ['m-k', 'stiffness_n_m'], ['m-z', 'damping_ratio'], ['m-dir', 'direction_deg']]) {
      $(`.${cls}`, row).dataset.pointer = `/modes/${i}/${key}`;
    }
  });
}

function sdSyncForm() {
  const explicit = $('#sd-source-modes').checked;
  $('#sd-bar-fields').hidden = explicit;
  $('#sd-modes-fields').hidden = !explicit;
  const damper = $('#sd-damper');
  damper.disabled = explicit;
  $('#sd-damper-note').hidden = !explicit;
  $('#sd-damper-fields').hidden = explicit || !damper.checked;
  const byRpm = $('#sd-speed-n').checked;
  for (const e of $$('#sd-form .vc')) e.hidden = byRpm;
  for (const e of $$('#sd-form .n')) e.hidden = !byRpm;
  $('#sd-clamp-length').disabled = $('#sd-winkler').disabled = $('#sd-clamp-kind').value === 'rigid';
}

/** The POST /v1/safe-depth document of the form, in SI units (each input's data-pointer says where it goes). */
function sdRequest() {
  const doc = {};
  if ($('#sd-source-modes').checked) {
    collect($('#sd-modes-table'), doc);
  } else {
    collect($('#sd-bar-fields'), doc);
    if ($('#sd-clamp-kind').value === 'rigid') doc.clamp = { kind: 'rigid' };
    if (doc.modal_damping !== undefined) doc.modal_damping = [doc.modal_damping];
    if ($('#sd-damper').checked) {
      collect($('#sd-damper-fields'), doc);
      const range = doc.damper_sweep && doc.damper_sweep.frequency_ratio;
      if (range) doc.damper_sweep.frequency_ratio = { from: 0.85, to: 1.1, ...range };
    }
  }
  return collect($('#sd-cutting-fields'), doc);
}

async function sdSubmit(ev) {
  ev.preventDefault();
  const form = $('#sd-form');
  const box = $('#sd-errors');
  const button = $('#sd-submit');
  clearProblem(box, form);
  button.disabled = true;
  try {
    const req = sdRequest();
    // A damper whose ζ_eq is not known yet: 202 with the sweep job; wait for it, then ask again.
    for (let round = 0; ; round++) {
      const r = await api('/v1/safe-depth?plots=true', { method: 'POST', json: req });
      if (r.status !== 202) { sdRender(r.data, req); break; }
      if (round >= 5) throw new ApiError(0, { detail: 'the damper sweep succeeded but the answer is still pending' });
      await sdWait(r.data);
    }
  } catch (e) {
    showProblem(box, e, form);
  } finally {
    $('#sd-progress').hidden = true;
    button.disabled = false;
  }
}

/** Polls the damper's sweep job of a 202 answer until it has succeeded (throws when it fails). */
async function sdWait(pending) {
  const box = $('#sd-progress');
  const text = $('#sd-progress-text');
  const bar = $('#sd-progress-bar');
  box.hidden = false;
  let job = pending.job;
  for (;;) {
    const parts = job.parts ? ` — ${job.parts.done} of ${job.parts.total} parts` : '';
    text.replaceChildren(`Computing the damper's equivalent damping ζ_eq (${job.status}${parts}). Job `,
      el('a', { href: `#jobs/${job.id}`, text: job.id.slice(0, 8) }), '.');
    box.dataset.jobId = job.id;
    setProgress(bar, job.progress);
    if (job.status === 'succeeded') return;
    if (job.status === 'failed' || job.status === 'cancelled') {
      const why = job.error ? `: ${job.error.message}` : '';
      throw new ApiError(0, { detail: `the damper sweep ${job.status}${why}`, errors: job.error?.errors || [] });
    }
    await sleep(1000);
    job = (await api(job.links.self)).data;
  }
}

function sdRender(doc, req) {
  const bore = req.cutting.bore_diameter_m;
  const vc = (rpm) => (bore ? fmt(rpm * Math.PI * bore) : '—');
  const depth = $('#sd-safe-depth');
  depth.replaceChildren(`${fmt(doc.safe_depth_m * 1e3, 3)} mm`, el('span', { class: 'sub', text: ` (${fmt(doc.safe_depth_m * 1e6, 3)} µm)` }));
  depth.dataset.valueM = String(doc.safe_depth_m);
  const modes = (doc.modes || []).map((m, i) => `${i + 1}: ${fmt(m.natural_frequency_hz)} Hz, ${nPerUm(m.stiffness_n_m)} N/µm, ζ ${pct(m.damping_ratio)} %`);
  $('#sd-numbers').replaceWith(Object.assign(kvTable([
    ['Spindle speed', `${fmt(doc.spindle_speed_rpm)} rpm` + (bore ? ` (v_c ${vc(doc.spindle_speed_rpm)} m/min)` : '')],
    ['Stability limit at this speed', `${mm(doc.limit_depth_m)} mm (${um(doc.limit_depth_m)} µm)`],
    ['Safety factor', fmt(doc.safety_factor)],
    ['Limiting lobe', String(doc.limiting_lobe)],
    ['Chatter frequency', `${fmt(doc.chatter_frequency_hz)} Hz`],
    ['a_lim,min (any speed)', `${mm(doc.min_depth_m)} mm (${um(doc.min_depth_m)} µm)`],
    typeof doc.zeta_eq === 'number' && ['Damper ζ_eq (mode 1)', `${pct(doc.zeta_eq)} %`],
  ], 2), { id: 'sd-numbers' }));
  $('#sd-modes').textContent = modes.length ? `Modes: ${modes.join('; ')}` : '';
  const kinds = { nearest_peak_below: 'nearest lobe peak below', nearest_peak_above: 'nearest lobe peak above', deepest_in_range: 'deepest in the range' };
  $('#sd-better tbody').replaceChildren(...tableRows((doc.better_speeds || []).map((b) => [kinds[b.kind] || b.kind,
    fmt(b.spindle_speed_rpm), vc(b.spindle_speed_rpm), um(b.safe_depth_m), um(b.limit_depth_m), fmt(b.chatter_frequency_hz), String(b.lobe_index)])));
  if (sdPlotUrl) URL.revokeObjectURL(sdPlotUrl);
  sdPlotUrl = null;
  const img = $('#sd-plot');
  const svg = doc.plots && doc.plots.lobes;
  if (svg) {
    sdPlotUrl = svgUrl(svg);
    img.src = sdPlotUrl;
  } else {
    img.removeAttribute('src');
  }
  img.hidden = $('#sd-plot-caption').hidden = !svg;
  $('#sd-result').hidden = false;
}

function sdInit() {
  sdModeRow('725.15', '0.8524', '0.45', '0');
  $('#sd-add-mode').addEventListener('click', () => sdModeRow());
  for (const e of $$('#sd-form input[type=radio], #sd-damper, #sd-clamp-kind')) e.addEventListener('change', sdSyncForm);
  $('#sd-form').addEventListener('submit', sdSubmit);
  sdSyncForm();
}

// ================================================================ Job result view
const DAMPING_METHODS = ['modal_fit', 'parametric', 'log_decrement', 'hilbert_envelope', 'half_power'];
const METHOD_NAMES = { modal_fit: 'modal fit', parametric: 'parametric', log_decrement: 'log decrement', hilbert_envelope: 'Hilbert envelope', half_power: 'half power' };

/** The key numbers of a result, per kind, in user units. */
const SUMMARIES = {
  modal: (r) => [
    kvTable([
      ['Static tip stiffness', `${nPerUm(r.static_tip_stiffness_n_m)} N/µm`],
      ['Bar mass', `${fmt(r.mass_kg)} kg`],
      ['Total length / clamped', `${mm(r.total_length_m)} mm / ${mm(r.clamp_length_m)} mm`],
    ]),
    dataTable(['mode', 'f [Hz]', 'tip modal stiffness [N/µm]', 'tip modal mass [g]', 'Φ(tip)'],
      r.modes.map((m) => [String(m.number), fmt(m.frequency_hz, 6), nPerUm(m.tip_modal_stiffness_n_m),
        fmt(m.tip_modal_mass_kg * 1e3), fmt(m.tip_phi)])),
  ],
  frf_sweep: (r) => {
    const f1 = r.model && r.model.natural_frequencies_hz ? r.model.natural_frequencies_hz[0] : NaN;
    const p = r.peak;
    const s = r.standard_peak;
    return [
      kvTable([
        p && ['ζ_eq (impact damper)', `${pct(p.zeta_eq)} %`],
        p && ['Peak gain |G|max', fmt(p.gain)],
        p && ['Peak at Ω/ω1', `${fmt(p.frequency_ratio)} (${fmt(p.frequency_ratio * f1)} Hz)`],
        s && ['Standard bar ζ', `${pct(s.zeta_eq)} %`],
        s && ['Standard bar peak gain', fmt(s.gain)],
        typeof r.zeta_ratio === 'number' && ['ζ ratio (damper / standard)', fmt(r.zeta_ratio)],
        ['Ensemble', String(r.ensemble)],
      ]),
      more(`All ${r.points.length} points`, dataTable(['Ω/ω1', 'f [Hz]', 'gain', 'RMS x [µm]', 'standard gain'],
        r.points.map((pt) => [fmt(pt.frequency_ratio), fmt(pt.frequency_hz), fmt(pt.gain && pt.gain.mean),
          um(pt.rms_x_m ? pt.rms_x_m.mean : NaN), fmt(pt.standard_gain)]))),
    ];
  },
  forced_response: (r) => {
    const impacts = (r.members || []).map((m) => m.impacts);
    return [kvTable([
      ['Excitation', `${fmt(r.excitation_frequency_hz)} Hz (Ω/ω1 = ${fmt(r.frequency_ratio)})`],
      ['Tip RMS x', `${um(r.rms_x_m.mean)} µm`],
      ['Tip RMS y', `${um(r.rms_y_m.mean)} µm`],
      ['Gain', fmt(r.gain)],
      ['Impacts', impacts.length ? impacts.join(', ') : '—'],
      r.energy && ['Energy balance error', `${fmt(r.energy.balance_relative_error * 100, 2)} %`],
    ])];
  },
  parametric_map: (r) => {
    const names = r.axes.map((a) => a.parameter);
    const where = (c) => names.map((n, i) => `${n} = ${fmt(c.values[i])}`).join(', ');
    const cellRows = (label, c) => c && [
      [label, where(c)],
      ['… peak RMS x', `${um(c.peak_rms_x_m)} µm at Ω/ω1 = ${fmt(c.peak_frequency_ratio)}`],
      ['… peak gain', fmt(c.peak_gain)],
      ['… ζ_eq', `${pct(c.zeta_eq)} %`],
    ];
    const best = r.cells[r.best_rms_cell];
    const bestZ = r.cells[r.best_zeta_cell];
    return [
      kvTable([...cellRows('Lowest peak RMS', best), ...(r.best_zeta_cell !== r.best_rms_cell ? cellRows('Highest ζ_eq', bestZ) : [])]),
      more(`All ${r.cells.length} cells`, dataTable([...names, 'peak RMS x [µm]', 'peak gain', 'ζ_eq [%]'],
        r.cells.map((c) => [...c.values.map((v) => fmt(v)), um(c.peak_rms_x_m), fmt(c.peak_gain), pct(c.zeta_eq)]))),
    ];
  },
  stability: (r) => [
    kvTable([
      ['a_lim,min', `${mm(r.min_depth_m)} mm (${um(r.min_depth_m)} µm)`],
      ['Chatter frequency at the minimum', `${fmt(r.min_depth_chatter_frequency_hz)} Hz`],
      ['Lobes', String((r.lobes || []).length)],
    ]),
    dataTable(['mode', 'f [Hz]', 'k [N/µm]', 'ζ [%]', 'direction [°]'],
      (r.modes || []).map((m, i) => [String(i + 1), fmt(m.natural_frequency_hz), nPerUm(m.stiffness_n_m), pct(m.damping_ratio), fmt(m.direction_deg)])),
  ],
  recording_analysis: (r) => r.recordings.flatMap((rec) => {
    const damping = (m) => {
      const k = DAMPING_METHODS.find((name) => m.damping[name] && m.damping[name].valid);
      return k ? `${pct(m.damping[k].damping_ratio)} (${METHOD_NAMES[k]})` : '—';
    };
    return [
      el('h4', { class: 'rec-name', text: uploadName(rec.file), dataset: { ref: rec.file } }),
      kvTable([
        ['Kind', rec.kind], ['Hits', String(rec.hits)],
        typeof rec.sample_rate_hz === 'number' && ['Sample rate', `${fmt(rec.sample_rate_hz, 6)} Hz`],
        rec.cutting && ['Cutting: acceleration RMS', `${fmt(rec.cutting.accel_rms_m_s2)} m/s² (threshold ${fmt(rec.cutting.threshold_rms_m_s2)}): ${rec.cutting.stable ? 'stable' : 'chatter'}`],
        rec.cutting && ['Cutting: dominant frequency', `${fmt(rec.cutting.dominant_frequency_hz)} Hz`],
      ]),
      rec.modes.length ? dataTable(['mode', 'f [Hz]', '± [Hz]', 'ζ [%]', 'k [N/µm]'], rec.modes.map((m, i) => [
        String(i + 1), fmt(m.frequency_hz.value, 6), fmt(m.frequency_hz.std_uncertainty, 2), damping(m),
        m.stiffness ? nPerUm(m.stiffness.modal_stiffness_n_m) : '—'])) : el('p', { class: 'note', text: 'No mode found.' }),
      rec.warnings.length ? el('ul', { class: 'warnings' }, rec.warnings.map((w) => el('li', { text: w.message }))) : null,
    ];
  }),
  reconcile: (r) => [
    el('p', { class: 'verdict', text: r.verdict }),
    r.chosen.length ? kvTable([['Chosen', r.chosen.join(', ')]]) : null,
    r.findings.length ? el('ul', { class: 'findings' }, r.findings.map((f) => el('li', { text: f }))) : null,
    r.comparisons.length ? more('Measured and model frequencies', dataTable(['record', 'mode', 'measured [Hz]', 'model [Hz]', 'after [Hz]'],
      r.comparisons.map((c) => [c.record, String(c.mode), fmt(c.measured_hz, 6), fmt(c.baseline_hz, 6), fmt(c.after_hz, 6)]))) : null,
    el('p', { class: 'note', text: r.validation }),
  ],
};

/** One job's status, key numbers, plots and exports, polled while it is unfinished. */
class JobView {
  constructor(host) {
    this.host = host;
    this.id = null;
    this.timer = null;
    this.urls = [];
    this.generation = 0;
    this.active = true;
    this.inFlight = false;
    this.finished = false;
  }

  open(id) {
    if (id === this.id) { this.resume(); return; }
    this.close();
    this.id = id;
    this.finished = false;
    const h = this.host;
    h.dataset.jobId = id;
    h.dataset.state = 'loading';
    h.hidden = false;
    h.replaceChildren(el('p', { class: 'note', text: `Loading job ${id} …` }));
    this.resume();
  }

  close() {
    clearTimeout(this.timer);
    this.timer = null;
    this.generation++;
    for (const u of this.urls) URL.revokeObjectURL(u);
    this.urls = [];
    this.id = null;
    this.host.replaceChildren();
    this.host.hidden = true;
    for (const k of ['jobId', 'status', 'state']) delete this.host.dataset[k];
  }

  pause() { this.active = false; clearTimeout(this.timer); this.timer = null; }

  resume() { this.active = true; this.schedule(0); }

  /** One poll chain at a time: none while a request is in flight, a timer is set, or nothing is left to poll. */
  schedule(ms) {
    if (!this.id || this.finished || !this.active || this.timer || this.inFlight) return;
    this.timer = setTimeout(() => { this.timer = null; this.poll(); }, ms);
  }

  async poll() {
    const gen = this.generation;
    this.inFlight = true;
    try {
      await this.pollOnce(gen);
    } catch (e) { // a document the view cannot show: say so rather than leave a rejected promise
      this.finished = true;
      this.host.dataset.state = 'error';
      this.host.append(el('div', { class: 'problem' }, el('p', { text: `This job cannot be shown: ${e.message}` })));
    } finally {
      this.inFlight = false;
      this.schedule(gen === this.generation ? 1000 : 0);
    }
  }

  async pollOnce(gen) {
    let job;
    try {
      job = (await api(`/v1/jobs/${encodeURIComponent(this.id)}`)).data;
    } catch (e) {
      if (gen !== this.generation) return;
      this.finished = true;
      this.host.dataset.state = 'error';
      this.host.replaceChildren(el('div', { class: 'problem' }, el('p', { text: e.message })));
      return;
    }
    if (gen !== this.generation) return;
    this.renderHeader(job);
    if (job.status === 'succeeded') {
      this.finished = true;
      await this.loadResult(job, gen);
    } else if (job.status === 'failed' || job.status === 'cancelled') {
      this.finished = true;
      if (job.error) this.body.append(jobError(job.error));
      else this.body.append(el('p', { text: 'The job was cancelled before it finished.' }));
      this.host.dataset.state = 'ready';
    }
  }

  renderHeader(job) {
    const h = this.host;
    h.dataset.status = job.status;
    const status = job.status + (job.cancel_requested && job.status === 'running' ? ' (cancel requested)' : '');
    const meta = kvTable([
      ['Job', el('code', { text: job.id })],
      ['Status', el('span', { class: `status status-${job.status}`, text: status })],
      ['Progress', el('span', {}, progressBar(job.progress), ` ${fmt(job.progress * 100, 3)} % (${job.parts.done} of ${job.parts.total} parts)`)],
      job.attempts > 1 && ['Attempts', String(job.attempts)],
      ['Submitted', when(job.created_at)],
      job.finished_at && ['Finished', when(job.finished_at)],
    ]);
    this.body = el('div', { class: 'job-body' });
    const cancellable = (job.status === 'queued' || job.status === 'running') && !job.cancel_requested;
    const cancel = cancellable && el('button', { type: 'button', class: 'cancel small', text: 'Cancel job', onclick: () => cancelJob(job.id) });
    h.replaceChildren(...[el('h3', { text: `${job.kind} job` }), meta, cancel, this.body].filter(Boolean));
  }

  async loadResult(job, gen) {
    const base = `/v1/jobs/${encodeURIComponent(job.id)}`;
    let result, plots, exports;
    try {
      [result, plots, exports] = await Promise.all([
        api(`${base}/result`).then((r) => r.data),
        api(`${base}/plots`).then((r) => r.data.plots || []),
        api(`${base}/exports`).then((r) => r.data.exports || []),
      ]);
    } catch (e) {
      if (gen !== this.generation) return;
      this.body.append(el('div', { class: 'problem' }, el('p', { text: `Could not load the result: ${e.message}` })));
      this.host.dataset.state = 'error';
      return;
    }
    if (gen !== this.generation) return;
    const summary = SUMMARIES[job.kind];
    try {
      this.body.append(el('section', { class: 'summary' }, summary ? summary(result) : el('p', { text: 'No summary for this kind.' })));
    } catch (e) {
      this.body.append(el('p', { class: 'note', text: `The summary could not be shown (${e.message}); see the exports.` }));
    }
    const naming = nameUploads(this.body);
    const figures = el('div', { class: 'plots' });
    this.body.append(figures);
    const loads = plots.map(async (p) => {
      const img = el('img', { class: 'plot', alt: p.title || p.name, dataset: { plotName: p.name } });
      figures.append(el('figure', {}, img, el('figcaption', { text: p.title || p.name })));
      try {
        const svg = (await api(p.url, { as: 'text' })).data;
        if (gen !== this.generation) return;
        const url = svgUrl(svg);
        this.urls.push(url);
        img.src = url;
        await img.decode();
      } catch (e) {
        img.dataset.failed = 'true';
        this.note(`Plot ${p.name} could not be shown: ${e.message}`);
      }
    });
    if (exports.length) {
      this.body.append(el('h4', { text: 'Downloads' }), el('ul', { class: 'exports' }, exports.map((x) => el('li', {},
        el('a', { class: 'export', href: x.url, download: x.filename, dataset: { format: x.format }, text: x.title,
          onclick: (ev) => { ev.preventDefault(); download(x.url, x.filename).catch((e) => this.note(`Download failed: ${e.message}`)); } }),
        el('span', { class: 'note', text: ` ${x.filename}` })))));
    }
    await Promise.all([...loads, naming]);
    if (gen === this.generation) this.host.dataset.state = 'ready';
  }

  note(text) { if (this.body) this.body.append(el('p', { class: 'note', text })); }
}

function jobError(err) {
  const details = err.details ? Object.entries(err.details).map(([k, v]) => [k, typeof v === 'object' ? JSON.stringify(v) : String(v)]) : [];
  return el('div', { class: 'problem job-error' },
    el('p', { class: 'detail' }, el('strong', { text: `${err.code}: ` }), err.message),
    (err.errors || []).length ? fieldErrors(err.errors) : null,
    details.length ? kvTable(details) : null);
}

// ================================================================ Jobs list
const jobView = new JobView($('#job-view'));
let jobsTimer = null;
let jobsInFlight = false;
let jobsOn = false;
let examplesLoaded = false;

function jobRow(job) {
  const row = el('tr', { class: 'job-row', tabindex: '0', dataset: { jobId: job.id } },
    el('td', { class: 'kind', title: job.id }), el('td', { class: 'created' }), el('td', { class: 'status' }),
    el('td', { class: 'prog' }, progressBar(0), el('span', { class: 'pct' })), el('td', { class: 'act' }));
  const open = () => { location.hash = `#jobs/${job.id}`; };
  row.addEventListener('click', (ev) => { if (!ev.target.closest('button')) open(); });
  row.addEventListener('keydown', (ev) => { if (ev.key === 'Enter' && ev.target === row) open(); });
  return row;
}

function updateJobRow(row, job) {
  row.dataset.status = job.status;
  $('.kind', row).textContent = job.kind;
  $('.created', row).textContent = when(job.created_at);
  $('.status', row).textContent = job.status + (job.cancel_requested && job.status === 'running' ? ' (cancelling)' : '');
  setProgress($('progress', row), job.progress);
  $('.pct', row).textContent = ` ${Math.round(job.progress * 100)} %`;
  const act = $('.act', row);
  const cancellable = (job.status === 'queued' || job.status === 'running') && !job.cancel_requested;
  const button = $('button.cancel', act);
  if (cancellable && !button) {
    act.append(el('button', { type: 'button', class: 'cancel small', text: 'Cancel', 'aria-label': `cancel ${job.kind} job ${job.id}`,
      onclick: () => cancelJob(job.id) }));
  } else if (!cancellable && button) {
    button.remove();
  }
  row.classList.toggle('selected', job.id === jobView.id);
}

async function cancelJob(id) {
  try {
    await api(`/v1/jobs/${encodeURIComponent(id)}`, { method: 'DELETE' });
    await refreshJobs();
  } catch (e) {
    $('#jobs-note').textContent = `Cancel failed: ${e.message}`;
  }
}

async function refreshJobs() {
  const { data } = await api('/v1/jobs?limit=50');
  const tbody = $('#jobs-table tbody');
  const rows = new Map($$('tr.job-row', tbody).map((r) => [r.dataset.jobId, r]));
  const order = data.jobs.map((job) => {
    const row = rows.get(job.id) || jobRow(job);
    updateJobRow(row, job);
    rows.delete(job.id);
    return row;
  });
  for (const stale of rows.values()) stale.remove();
  const current = Array.from(tbody.children);
  if (current.length !== order.length || current.some((r, i) => r !== order[i])) tbody.replaceChildren(...order);
  $('#jobs-note').textContent = data.jobs.length ? '' : '(no jobs yet)';
}

/** Polls the job list every second while the Jobs tab is visible (one chain at a time). */
function jobsPolling(on, delay = 0) {
  jobsOn = on;
  if (!on) { clearTimeout(jobsTimer); jobsTimer = null; }
  if (!on || jobsTimer || jobsInFlight) return;
  jobsTimer = setTimeout(async () => {
    jobsTimer = null;
    jobsInFlight = true;
    try {
      await refreshJobs();
    } catch (e) {
      $('#jobs-note').textContent = `Job list: ${e.message}`;
    } finally {
      jobsInFlight = false;
    }
    jobsPolling(jobsOn, 1000);
  }, delay);
}

/** The example documents of POST /v1/jobs, from the OpenAPI document. */
async function loadExamples() {
  if (examplesLoaded) return;
  examplesLoaded = true;
  try {
    const { data } = await api('/openapi.json');
    const examples = data.paths['/v1/jobs'].post.requestBody.content['application/json'].examples || {};
    const select = $('#job-example');
    for (const [name, ex] of Object.entries(examples)) {
      select.append(el('option', { value: name, text: ex.summary || name }));
    }
    select.addEventListener('change', () => {
      const ex = examples[select.value];
      if (ex) $('#job-doc').value = JSON.stringify(ex.value, null, 2);
    });
  } catch (e) {
    $('#job-example').disabled = true;
  }
}

/** Submits the JSON text of a textarea as a job; returns the job or null (the problem is shown in `box`). */
async function submitDocument(text, box, form) {
  clearProblem(box, form);
  try {
    JSON.parse(text);
  } catch (e) {
    showProblem(box, new Error(`The document is not JSON: ${e.message}`), form);
    return null;
  }
  try {
    const { data } = await api('/v1/jobs', { method: 'POST', body: text });
    return data.job;
  } catch (e) {
    showProblem(box, e, form);
    return null;
  }
}

function jobsInit() {
  $('#job-form').addEventListener('submit', async (ev) => {
    ev.preventDefault();
    const button = $('#job-submit');
    button.disabled = true;
    const job = await submitDocument($('#job-doc').value, $('#job-errors'), $('#job-form'));
    button.disabled = false;
    if (job) {
      location.hash = `#jobs/${job.id}`;
      refreshJobs().catch(() => {});
    }
  });
}

// ================================================================ Recordings
const recView = new JobView($('#rec-job-view'));
const uploads = []; // {doc: UploadDoc, entry: the form card}
const FORMATS = ['csv', 'wav', 'npy', 'lvm', 'uff58', 'frf'];
const QUANTITIES = ['force', 'acceleration', 'velocity', 'displacement'];
const DEFAULT_UNIT = { force: 'N', acceleration: 'm/s2', velocity: 'm/s', displacement: 'm' };

const uploadNames = new Map(); // ref → file name, from this page's uploads or GET /v1/uploads/{id}
const shortRef = (ref) => (ref.length > 20 ? `${ref.slice(0, 15)}…` : ref);
const uploadName = (ref) => (uploadNames.has(ref) ? `${uploadNames.get(ref)} (${shortRef(ref)})` : ref);

/** Replaces upload refs in the headings under `root` by the uploads' file names. */
async function nameUploads(root) {
  for (const h of $$('[data-ref^="upload:"]', root)) {
    const ref = h.dataset.ref;
    if (!uploadNames.has(ref)) {
      try {
        uploadNames.set(ref, (await api(`/v1/uploads/${encodeURIComponent(ref.slice(7))}`)).data.filename);
      } catch (_) {
        continue; // the heading keeps the ref
      }
    }
    h.textContent = uploadName(ref);
  }
}

function guessFormat(name) {
  const ext = name.toLowerCase().split('.').pop();
  if (ext === 'uff' || ext === 'unv') return 'uff58';
  if (ext === 'txt') return 'frf';
  return FORMATS.includes(ext) ? ext : 'csv';
}

/** Reads a CSV header such as `time_s,force_N,accel_m_s2` into a time column and channels, when it names them. */
async function guessCsv(file) {
  const head = (await file.slice(0, 4096).text()).split(/\r?\n/)[0] || '';
  const cols = head.split(/[,;\t]/).map((c) => c.trim()).filter(Boolean);
  const out = { time: null, channels: [] };
  const prefixes = { force: 'force', f: 'force', accel: 'acceleration', acc: 'acceleration', a: 'acceleration',
    acceleration: 'acceleration', vel: 'velocity', velocity: 'velocity', disp: 'displacement', displacement: 'displacement' };
  for (const c of cols) {
    const [prefix, ...rest] = c.split('_');
    const p = prefix.toLowerCase();
    if (p === 'time' || p === 't') out.time = c;
    else if (prefixes[p]) out.channels.push({ column: c, quantity: prefixes[p], unit: rest.length ? rest.join('/') : DEFAULT_UNIT[prefixes[p]] });
  }
  return out;
}

function channelRow(entry, ch = {}) {
  const n = $$('.chan', entry).length + 1;
  const i = entry.dataset.index;
  const quantity = el('select', { class: 'c-quantity', 'aria-label': `file ${i} channel ${n} quantity` },
    QUANTITIES.map((q) => el('option', { value: q, text: q, selected: q === (ch.quantity || 'acceleration') })));
  const unit = el('input', { class: 'c-unit', list: 'units', value: ch.unit || DEFAULT_UNIT[quantity.value], size: '6', 'aria-label': `file ${i} channel ${n} unit` });
  quantity.addEventListener('change', () => { unit.value = DEFAULT_UNIT[quantity.value]; });
  const row = el('tr', { class: 'chan' },
    el('td', {}, el('input', { class: 'c-column', value: ch.column ?? '', size: '12', placeholder: 'name or index', 'aria-label': `file ${i} channel ${n} column name or 0-based index` })),
    el('td', {}, quantity), el('td', {}, unit),
    el('td', {}, el('input', { class: 'c-cal', type: 'number', step: 'any', size: '6', placeholder: '1', 'aria-label': `file ${i} channel ${n} calibration factor` })),
    el('td', {}, el('button', { type: 'button', class: 'small', text: '×', 'aria-label': `remove channel ${n}`, onclick: () => row.remove() })));
  $('tbody', entry).append(row);
}

async function addUploadEntry(doc, file) {
  const i = uploads.length;
  const id = (name) => `rec-${name}-${i}`;
  const field = (name, label, props = {}) => [el('label', { for: id(name), text: label }), el('input', { id: id(name), class: `r-${name}`, ...props })];
  const format = el('select', { id: id('format'), class: 'r-format' },
    FORMATS.map((f) => el('option', { value: f, text: f, selected: f === guessFormat(doc.filename) })));
  const entry = el('fieldset', { class: 'rec-entry', dataset: { ref: doc.ref, index: String(i) } },
    el('legend', {}, el('label', { class: 'inline' }, el('input', { type: 'checkbox', class: 'r-include', id: id('include'), checked: true }), ` ${doc.filename}`)),
    el('p', { class: 'note' }, el('code', { class: 'ref', text: doc.ref }), ` ${fmt(doc.size_bytes / 1024, 3)} KiB${doc.deduplicated ? ' (stored before)' : ''}`),
    el('div', { class: 'grid' },
      el('label', { for: id('format'), text: 'Format' }), format,
      ...field('time', 'Time column (name or index)', { placeholder: 'none' }),
      ...field('rate', 'Sample rate [Hz]', { type: 'number', step: 'any', placeholder: 'from the file' }),
      ...field('overhang', 'Overhang [mm]', { type: 'number', step: 'any' }),
      ...field('sensor', 'Sensor from tip [mm]', { type: 'number', step: 'any' }),
      ...field('impact', 'Impact from tip [mm]', { type: 'number', step: 'any' }),
      ...field('notes', 'Notes', {})),
    el('table', { class: 'edit' },
      el('thead', {}, el('tr', {}, ['column', 'quantity', 'unit', 'calibration', ''].map((h) => el('th', { scope: 'col', text: h })))),
      el('tbody')),
    el('button', { type: 'button', class: 'small', text: 'Add channel', onclick: () => channelRow(entry) }));
  uploads.push({ doc, entry });
  $('#rec-entries').append(entry);
  let guess = { time: null, channels: [] };
  if (format.value === 'csv' && file) {
    try { guess = await guessCsv(file); } catch (_) { /* no header guess */ }
  }
  if (guess.time) $('.r-time', entry).value = guess.time;
  if (guess.channels.length) guess.channels.forEach((c) => channelRow(entry, c));
  else channelRow(entry);
  $('#rec-analyze').disabled = false;
  $('#rec-empty').hidden = true;
}

async function uploadFiles(ev) {
  ev.preventDefault();
  const box = $('#rec-upload-errors');
  clearProblem(box);
  const files = Array.from($('#rec-files').files);
  if (!files.length) { showProblem(box, new Error('Choose one or more files first.')); return; }
  const button = $('#rec-upload');
  button.disabled = true;
  try {
    for (const file of files) {
      const form = new FormData();
      form.append('file', file, file.name);
      const { data } = await api('/v1/uploads', { method: 'POST', body: form });
      uploadNames.set(data.ref, data.filename);
      if (!uploads.some((u) => u.doc.ref === data.ref)) await addUploadEntry(data, file);
    }
    $('#rec-files').value = '';
  } catch (e) {
    showProblem(box, e);
  } finally {
    button.disabled = false;
  }
}

/** The recording_analysis document of the included uploads (SI units). */
function recManifest() {
  const recordings = [];
  const colRef = (s) => (/^\d+$/.test(s) ? Number(s) : s);
  for (const { doc, entry } of uploads) {
    if (!$('.r-include', entry).checked) continue;
    const j = recordings.length;
    const v = (cls) => $(`.r-${cls}`, entry).value.trim();
    const n = (cls, scale) => (v(cls) === '' ? null : clean(Number(v(cls)) * scale));
    const rec = { file: doc.ref, format: v('format') };
    for (const [cls, key] of [['format', 'format'], ['time', 'time_column'], ['rate', 'sample_rate_hz'], ['overhang', 'overhang_m'],
      ['sensor', 'sensor_from_tip_m'], ['impact', 'impact_from_tip_m'], ['notes', 'notes']]) {
      $(`.r-${cls}`, entry).dataset.pointer = `/recordings/${j}/${key}`;
    }
    if (v('time') !== '') rec.time_column = colRef(v('time'));
    for (const [cls, key, scale] of [['rate', 'sample_rate_hz', 1], ['overhang', 'overhang_m', 1e-3],
      ['sensor', 'sensor_from_tip_m', 1e-3], ['impact', 'impact_from_tip_m', 1e-3]]) put(rec, key, n(cls, scale));
    if (v('notes') !== '') rec.notes = v('notes');
    rec.channels = $$('.chan', entry).map((row, k) => {
      for (const c of ['c-column', 'c-quantity', 'c-unit', 'c-cal']) $(`.${c}`, row).dataset.pointer = `/recordings/${j}/channels/${k}`;
      const col = $('.c-column', row).value.trim();
      const ch = { quantity: $('.c-quantity', row).value, unit: $('.c-unit', row).value.trim() };
      if (col !== '') ch[/^\d+$/.test(col) ? 'index' : 'column'] = colRef(col);
      return put(ch, 'calibration', num($('.c-cal', row)));
    });
    recordings.push(rec);
  }
  const options = put({}, 'kind', $('#rec-kind').value || null);
  const [fmin, fmax] = [num('rec-fmin'), num('rec-fmax')];
  if (fmin !== null || fmax !== null) options.frequency_range_hz = [fmin ?? 0, fmax ?? 1e9];
  put(options, 'max_modes', num('rec-max-modes'));
  const manifest = { kind: 'recording_analysis', recordings };
  if (Object.keys(options).length) manifest.options = options;
  return manifest;
}

async function recAnalyze(ev) {
  ev.preventDefault();
  const button = $('#rec-analyze');
  button.disabled = true;
  try {
    let text;
    try {
      text = JSON.stringify(recManifest());
    } catch (e) {
      showProblem($('#rec-errors'), e, $('#rec-form'));
      return;
    }
    const job = await submitDocument(text, $('#rec-errors'), $('#rec-form'));
    if (job) recView.open(job.id);
  } finally {
    button.disabled = false;
  }
}

function recordingsInit() {
  $('#rec-upload-form').addEventListener('submit', uploadFiles);
  $('#rec-form').addEventListener('submit', recAnalyze);
  $('#rec-show-doc').addEventListener('click', () => {
    try {
      $('#rec-doc').value = JSON.stringify(recManifest(), null, 2);
    } catch (e) {
      showProblem($('#rec-errors'), e, $('#rec-form'));
    }
  });
  $('#rec-doc-form').addEventListener('submit', async (ev) => {
    ev.preventDefault();
    const button = $('#rec-doc-submit');
    button.disabled = true;
    const job = await submitDocument($('#rec-doc').value, $('#rec-doc-errors'), $('#rec-doc-form'));
    button.disabled = false;
    if (job) recView.open(job.id);
  });
}

// ================================================================ navigation
const VIEWS = ['safe-depth', 'jobs', 'recordings'];

function route() {
  const [name, id] = (location.hash.slice(1) || 'safe-depth').split('/');
  const view = VIEWS.includes(name) ? name : 'safe-depth';
  for (const v of VIEWS) {
    $(`#view-${v}`).hidden = v !== view;
    const link = $(`#nav-${v}`);
    if (v === view) link.setAttribute('aria-current', 'page'); else link.removeAttribute('aria-current');
  }
  const visible = document.visibilityState === 'visible';
  jobsPolling(view === 'jobs' && visible);
  if (view === 'jobs') {
    loadExamples();
    if (id) jobView.open(decodeURIComponent(id)); else jobView.close();
    $('#job-view-empty').hidden = Boolean(id);
    for (const r of $$('#jobs-table tr.job-row')) r.classList.toggle('selected', r.dataset.jobId === jobView.id);
    if (visible) jobView.resume();
  } else {
    jobView.pause();
  }
  if (view === 'recordings' && visible) recView.resume(); else recView.pause();
}

function init() {
  const key = $('#api-key');
  key.value = apiKey();
  key.addEventListener('change', () => {
    if (key.value.trim()) localStorage.setItem(KEY_STORE, key.value.trim()); else localStorage.removeItem(KEY_STORE);
  });
  $('#key-form').addEventListener('submit', (ev) => ev.preventDefault());
  sdInit();
  jobsInit();
  recordingsInit();
  window.addEventListener('hashchange', route);
  document.addEventListener('visibilitychange', route);
  route();
}

init();
