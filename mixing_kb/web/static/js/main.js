// The page: ontology switcher and upload, graph, search, details, query builder, inference.
import { api, enc, upload } from './api.js';
import { clearError, progress, showError } from './dom.js';
import { GraphView } from './graph.js';
import { SearchBox } from './search.js';
import { clearDetails, renderDetails } from './details.js';
import { QueryBuilderPanel } from './querybuilder.js';
import { InferencePanel } from './inference.js';
import { SimulationPanel } from './simulation.js';

const state = { ontology: 'mixing', views: ['classes'], ontologies: [] };
const $ = (id) => document.getElementById(id);

const graph = new GraphView($('graph'), {
  legend: $('legend'),
  status: $('graph-status'),
  onSelect: (id) => showDetails(id),
});
const detailsPanel = () => document.querySelector('[data-tab-body=details]');
// a node the graph does not draw (a property, an individual) still shows its details
const focusOrShow = (id) => { if (!graph.focus(id)) showDetails(id); };
function showDetails(id) {
  renderDetails(detailsPanel(), { ontology: state.ontology, id, onFocus: focusOrShow });
  selectTab('details');
}
window.graphView = graph; // for the browser tests and the big-graph benchmark

function selectTab(name) {
  for (const tab of document.querySelectorAll('[role=tab]')) tab.setAttribute('aria-selected', tab.dataset.tab === name ? 'true' : 'false');
  for (const body of document.querySelectorAll('[data-tab-body]')) body.hidden = body.dataset.tabBody !== name;
}
for (const tab of document.querySelectorAll('[role=tab]')) tab.addEventListener('click', () => selectTab(tab.dataset.tab));

async function loadGraph(id) {
  graph.setState('loading');
  clearError();
  const t0 = performance.now();
  try {
    const views = state.views.filter((v) => v !== 'classes');
    const data = await api.get(`/api/ontologies/${enc(id)}/graph${views.length ? `?views=${views.join(',')}` : ''}`);
    graph.metrics.fetchMs = performance.now() - t0;
    if (state.ontology !== id) clearDetails(detailsPanel());
    state.ontology = id;
    graph.load(data);
    queryBuilder.reset();
  } catch (err) {
    graph.setState('error');
    showError('The graph could not be loaded.', err);
  }
}

async function refreshList(selected) {
  try {
    const data = await api.get('/api/ontologies');
    state.ontologies = data.ontologies || data;
  } catch (err) {
    showError('The list of ontologies could not be loaded.', err);
    return;
  }
  const select = $('ontology-select');
  select.replaceChildren(...state.ontologies.map((o) => {
    const opt = document.createElement('option');
    opt.value = o.id;
    opt.textContent = `${o.name || o.id} (${o.stats ? o.stats.classes : '?'} classes)`;
    return opt;
  }));
  select.value = selected || state.ontology;
}

$('ontology-select').addEventListener('change', (e) => loadGraph(e.target.value));

$('upload').addEventListener('change', async (e) => {
  const file = e.target.files[0];
  if (!file) return;
  clearError();
  progress(0, `Uploading ${file.name}…`);
  try {
    const record = await upload(file, (f) => progress(f * 0.5, f < 1 ? `Uploading ${file.name}… ${Math.round(f * 100)}%` : `Reading ${file.name}…`));
    progress(0.75, `Drawing ${record.name} (${record.stats.classes} classes)…`);
    await refreshList(record.id);
    await loadGraph(record.id);
    progress(null);
  } catch (err) {
    progress(null);
    const title = err.code === 'unsupported_format' ? 'Unsupported file type.'
      : err.code === 'parse_error' ? 'The ontology could not be parsed.'
        : err.code === 'unsafe_input' ? 'The file was refused.'
          : err.code === 'too_large' || err.status === 413 ? 'The file is too large.'
            : 'The ontology could not be loaded.';
    showError(title, err);
  } finally {
    e.target.value = '';
  }
});

$('views-toggle').addEventListener('click', () => {
  const all = state.views.length > 1;
  state.views = all ? ['classes'] : ['classes', 'individuals', 'properties'];
  $('views-toggle').textContent = all ? '+ individuals & properties' : '− individuals & properties';
  loadGraph(state.ontology);
});

$('export-png').addEventListener('click', () => graph.exportPNG(state.ontology));
$('export-json').addEventListener('click', () => graph.exportJSON(state.ontology));

new SearchBox({
  input: $('search-input'),
  button: $('search-button'),
  list: $('search-suggestions'),
  ontology: () => state.ontology,
  onFocus: (hit) => { if (hit.kind !== 'class' || !graph.focus(hit.id)) showDetails(hit.id); },
});

const queryBuilder = new QueryBuilderPanel($('qb'), { ontology: () => state.ontology, graph });
const simulation = new SimulationPanel($('sim'));
new InferencePanel({
  form: $('infer-form'),
  result: $('infer-result'),
  graph,
  onResult: (request, answer) => simulation.setPlan(request, answer),
});

window.addEventListener('error', (e) => showError('Something went wrong on this page.', e.error || e.message));
window.addEventListener('unhandledrejection', (e) => showError('Something went wrong on this page.', e.reason));

const listed = refreshList('mixing');
if (typeof vis === 'undefined') {
  graph.setState('error'); // the server's notice in the error box says to run npm ci; keep its words
  if ($('error').hidden) showError('The graph library did not load.', 'Reload the page; if this stays, run npm ci in the project folder.');
} else {
  listed.then(() => loadGraph('mixing'));
}
