// boresim web page, part 4 of 5: uploads, manifests, analyses and reconciles (after common.js and jobs.js).
'use strict';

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
