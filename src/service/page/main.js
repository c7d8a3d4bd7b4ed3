// boresim web page, part 5 of 5: tabs, navigation and start-up (loaded last).
'use strict';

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
