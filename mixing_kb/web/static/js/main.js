// The page: ontology switcher and upload, graph, search, details, query builder, inference.
import { api, enc } from './api.js';
import { clearError, showError } from './dom.js';
import { GraphView } from './graph.js';
import { SearchBox } from './search.js';
import { renderDetails } from './details.js';
import { QueryBuilderPanel } from './querybuilder.js';
import { InferencePanel } from './inference.js';
import { SimulationPanel } from './simulation.js';
import { OntologySwitcher } from './switcher.js';
import { Tabs } from './tabs.js';

const state = { ontology: 'mixing', views: ['classes'] };
const $ = (id) => document.getElementById(id);

const graph = new GraphView($('graph'), {
  legend: $('legend'),
  status: $('graph-status'),
  onSelect: (id) => {
    renderDetails(document.querySelector('[data-tab-body=details]'), graph, id, (nid) => graph.focus(nid));
    selectTab('details');
  },
});
window.graphView = graph; // for the browser tests and the big-graph benchmark

const tabs = new Tabs(document.querySelector('.tabs[role=tablist]'));
const selectTab = (name) => tabs.select(name);

async function loadGraph(id) {
  graph.setState('loading');
  clearError();
  const t0 = performance.now();
  try {
    const views = state.views.filter((v) => v !== 'classes');
    const data = await api.get(`/api/ontologies/${enc(id)}/graph${views.length ? `?views=${views.join(',')}` : ''}`);
    graph.metrics.fetchMs = performance.now() - t0;
    state.ontology = id;
    graph.load(data);
    queryBuilder.reset();
  } catch (err) {
    graph.setState('error');
    showError('The graph could not be loaded.', err);
  }
}

const switcher = new OntologySwitcher({
  select: $('ontology-select'),
  uploadButton: $('upload-button'),
  input: $('upload'),
  deleteButton: $('ontology-delete'),
  onSwitch: (id) => loadGraph(id),
  current: () => state.ontology,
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
  onFocus: (hit) => { if (!graph.focus(hit.id)) showError('That class is not in the drawn graph.', ''); },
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

const listed = switcher.refresh('mixing');
if (typeof vis === 'undefined') {
  graph.setState('error'); // the server's notice in the error box says to run npm ci; keep its words
  if ($('error').hidden) showError('The graph library did not load.', 'Reload the page; if this stays, run npm ci in the project folder.');
} else {
  listed.then(() => loadGraph('mixing'));
}
