// The inference builder: task, ingredients, tool and container from /api/vocabulary; the answer as
// a graph of the classes involved, the task tree, action radii, warnings and refusals in words.
import { api } from './api.js';
import { h, showError } from './dom.js';
import { groupColours, styleData, visOptions } from './graph.js';

const TYPE_GROUP = {
  LiquidIngredient: 'liquid', SemiLiquidIngredient: 'semiliquid', PowderIngredient: 'powder', SolidIngredient: 'solid',
};
const TYPE_LABEL = {
  LiquidIngredient: 'liquid', SemiLiquidIngredient: 'semi-liquid', PowderIngredient: 'powder', SolidIngredient: 'solid',
};

const fmt = (x) => (typeof x === 'number' ? Number(x.toPrecision(6)).toString() : String(x));

export class InferencePanel {
  constructor({ form, result, graph, onResult }) {
    this.form = form;
    this.result = result;
    this.graph = graph;
    this.onResult = onResult || (() => {});
    this.network = null;
    this.last = null;
    form.addEventListener('submit', (e) => { e.preventDefault(); this.submit(); });
    this.fill();
  }

  async fill() {
    try {
      const v = await api.get('/api/vocabulary');
      const task = this.form.querySelector('#infer-task');
      task.replaceChildren(...v.tasks.map((t) => h('option', { value: t.label }, `${t.label} (${(t.verb_forms || []).slice(0, 3).join(', ')})`)));
      const ingredients = this.form.querySelector('#infer-ingredients');
      const byType = new Map();
      for (const ing of v.ingredients) {
        if (!byType.has(ing.type)) byType.set(ing.type, []);
        byType.get(ing.type).push(ing);
      }
      ingredients.replaceChildren(...[...byType.entries()].map(([type, items]) => h('optgroup', { label: TYPE_LABEL[type] || type },
        items.map((ing) => h('option', { value: ing.label, 'data-type': ing.type }, `${ing.label} — ${TYPE_LABEL[ing.type] || ing.type}`)))));
      const tool = this.form.querySelector('#infer-tool');
      tool.append(...v.tools.filter((t) => t.dimensions).map((t) => h('option', { value: t.label }, `${t.label} (${t.dimensions.join(' × ')} m)`)));
      const container = this.form.querySelector('#infer-container');
      container.append(...v.containers.filter((c) => c.dimensions).map((c) => h('option', { value: c.label }, `${c.label} (${c.dimensions.join(' × ')} m)`)));
      this.form.dataset.ready = 'true';
    } catch (err) {
      showError('The inference builder could not load the vocabulary.', err);
    }
  }

  request() {
    const get = (id) => this.form.querySelector(id);
    const body = {
      task: get('#infer-task').value,
      ingredients: [...get('#infer-ingredients').selectedOptions].map((o) => o.value),
    };
    if (get('#infer-tool').value) body.tool = get('#infer-tool').value;
    if (get('#infer-container').value) body.container = get('#infer-container').value;
    if (get('#infer-hermit').checked) body.reasoner = 'hermit';
    return body;
  }

  async submit() {
    const body = this.request();
    if (!body.ingredients.length) {
      this.result.replaceChildren(h('div', { class: 'refusal', 'data-testid': 'infer-error' }, 'Choose at least one ingredient.'));
      return;
    }
    const button = this.form.querySelector('#infer-submit');
    button.disabled = true;
    this.result.replaceChildren(h('p', { class: 'hint' }, body.reasoner ? 'Asking HermiT… (about a second)' : 'Inferring…'));
    try {
      const answer = await api.post('/api/infer', body);
      this.last = { request: body, answer };
      this.render(answer);
      this.onResult(body, answer);
    } catch (err) {
      this.last = null;
      this.renderError(err);
      this.onResult(body, null);
    } finally {
      button.disabled = false;
    }
  }

  renderError(err) {
    const box = h('div', { class: 'refusal', 'data-testid': 'infer-error' }, h('strong', {}, err.code === 'no_rule' ? 'No rule applies. ' : 'Cannot infer. '), err.message);
    if (err.code === 'no_rule' && err.details.supported) {
      box.append(h('div', {}, 'Supported for this task: ', err.details.supported.map((s) => s.map((t) => TYPE_LABEL[t] || t).join(' + ')).join('; '), '.'));
    }
    this.result.replaceChildren(box);
  }

  render(a) {
    const radius = (m) => (m.action_radius ? `${fmt(m.action_radius.lower)} – ${fmt(m.action_radius.upper)} m` : 'not computed');
    const params = (p) => Object.entries(p).filter(([k]) => k !== 'motion' && k !== 'action_radius')
      .map(([k, v]) => (v && typeof v === 'object' ? `${k}: ${JSON.stringify(v)}` : `${k}: ${Array.isArray(v) ? v.join(', ') : fmt(v)}`)).join('; ');
    this.result.replaceChildren(
      h('p', {}, h('strong', {}, a.motions.map((m) => m.label || m.name).join(' → ')), ` for ${a.task.label} with `,
        a.ingredients.map((i) => `${i.label} (${TYPE_LABEL[i.type] || i.type})`).join(', ')),
      h('p', { class: 'hint', 'data-testid': 'infer-rule' }, `Rule ${a.rule.name}: ${a.rule.text}`),
      ...a.warnings.map((w) => h('div', { class: 'warning', 'data-testid': 'infer-warning' }, w)),
      h('div', { class: 'mini-graph', 'data-testid': 'infer-graph' }),
      h('table', { 'data-testid': 'infer-motions' },
        h('tr', {}, h('th', {}, 'Motion'), h('th', {}, 'Action radius'), h('th', {}, 'Fits'), h('th', {}, 'Parameters')),
        a.motions.map((m) => h('tr', {}, h('td', {}, m.name), h('td', {}, radius(m)),
          h('td', {}, m.feasible === null ? '–' : (m.feasible ? 'yes' : 'NO')), h('td', {}, params(m.parameters))))),
      h('table', { 'data-testid': 'task-tree' },
        h('tr', {}, h('th', {}, 'Step'), h('th', {}, 'Action'), h('th', {}, 'Parameters')),
        a.task_tree.map((s) => h('tr', {}, h('td', {}, s.step), h('td', {}, s.action), h('td', {}, params(s.parameters))))),
      h('details', {}, h('summary', {}, 'Why'), h('ul', { 'data-testid': 'infer-explanation' }, a.explanation.map((e) => h('li', {}, e)))),
    );
    this.drawGraph(a);
    this.result.scrollIntoView({ block: 'start' }); // the answer sits below the form
  }

  drawGraph(a) {
    const nodes = new Map();
    const edges = [];
    const add = (id, label, group, title) => { if (!nodes.has(id)) nodes.set(id, { id, label, group, kind: 'class', title: title || id }); };
    const link = (from, to, label) => edges.push({ id: `${from}|${label}|${to}`, from, to, label, kind: label === 'subClassOf' ? 'subClassOf' : 'restriction' });
    add(a.task.iri, a.task.label, 'task');
    for (const ing of a.ingredients) {
      add(ing.iri, ing.label, TYPE_GROUP[ing.type] || 'ingredient');
      link(a.task.iri, ing.iri, 'hasIngredient');
      if (!ing.iri.endsWith(`#${ing.type}`)) {
        const typeIri = `http://www.ease-crc.org/ont/mixing#${ing.type}`;
        add(typeIri, TYPE_LABEL[ing.type] || ing.type, TYPE_GROUP[ing.type] || 'ingredient');
        link(ing.iri, typeIri, 'subClassOf');
      }
    }
    if (a.tool && a.tool.iri) { add(a.tool.iri, a.tool.label, 'tool'); link(a.task.iri, a.tool.iri, 'useTool'); }
    if (a.container && a.container.iri) { add(a.container.iri, a.container.label, 'container'); link(a.task.iri, a.container.iri, 'useContainer'); }
    add(a.motion.iri, a.motion.label || a.motion.name, 'motion');
    link(a.task.iri, a.motion.iri, 'performMotion');
    let previous = null;
    for (const m of a.motions) {
      if (m.iri !== a.motion.iri) {
        add(m.iri, m.label || m.name, 'motion');
        link(a.motion.iri, m.iri, previous ? 'then' : 'hasMotion');
        if (previous) link(previous, m.iri, 'followedBy');
      }
      previous = m.iri;
    }
    const groups = { task: {}, liquid: {}, semiliquid: {}, powder: {}, solid: {}, ingredient: {}, tool: {}, container: {}, motion: {} };
    const styled = styleData({ nodes: [...nodes.values()], edges });
    const options = visOptions(styled.nodes.length, groupColours(groups), { mini: true });
    options.edges.scaling.label.drawThreshold = 1;
    if (this.network) this.network.destroy();
    this.network = new vis.Network(this.result.querySelector('[data-testid=infer-graph]'), styled, options);
  }
}
