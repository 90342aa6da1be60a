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

const fmt = (x) => (typeof x === 'number' ? Number(x.toPrecision(6)).toString().replace('-', '−') : String(x));
const metres = (x) => `${fmt(x)} m`;
const words = (key) => key.replace(/_m$/, '').replace(/_/g, ' ');
const FIELDS = { task: '#infer-task', tool: '#infer-tool', container: '#infer-container' };

// An action radius in words: the range, or why there is no room for the tool.
export function radiusWords(r) {
  if (!r) return 'not computed (name a tool and a container)';
  if (r.upper < 0) return `no room: the tool is too wide, its upper limit would be ${metres(r.upper)}, below zero`;
  if (r.upper < r.lower) return `no room: the upper limit ${metres(r.upper)} is below the lower limit ${metres(r.lower)}`;
  return `${fmt(r.lower)} – ${metres(r.upper)}`;
}

// A step's or a motion's parameters in words, never as JSON.
export function paramWords(params) {
  const out = [];
  for (const [key, value] of Object.entries(params)) {
    if (key === 'motion') continue;
    if (key === 'tool' && value === null) {
      if (!('tools_that_fit' in params)) out.push('no tool named');
    } else if (key === 'tools_that_fit') {
      out.push(value.length ? `no tool named; these fit: ${value.join(', ')}` : 'no tool named, and none fits');
    } else if (key === 'action_radius') {
      out.push(`action radius ${radiusWords(value)}`);
    } else if (key === 'start_radius_m') {
      out.push(value === null ? 'start radius not computed' : value < 0 ? 'no start radius: no room' : `start radius ${metres(value)}`);
    } else if (value === null) {
      out.push(`${words(key)}: none named`);
    } else if (Array.isArray(value)) {
      out.push(`${words(key)}: ${value.map(fmt).join(', ')}`);
    } else if (typeof value === 'object') {
      out.push(`${words(key)}: ${paramWords(value)}`);
    } else {
      out.push(`${words(key)}: ${fmt(value)}`);
    }
  }
  return out.join('; ');
}

export class InferencePanel {
  constructor({ form, result, graph, onResult }) {
    this.form = form;
    this.result = result;
    this.graph = graph;
    this.onResult = onResult || (() => {});
    this.network = null;
    this.last = null;
    this.ingredients = [];
    this.ingredientInput = form.querySelector('#infer-ingredient');
    this.chips = form.querySelector('[data-testid=infer-ingredients]');
    form.addEventListener('submit', (e) => { e.preventDefault(); this.submit(); });
    form.querySelector('#infer-ingredient-add').addEventListener('click', () => this.addTyped());
    this.ingredientInput.addEventListener('keydown', (e) => {
      if ((e.key === 'Enter' && this.ingredientInput.value.trim()) || e.key === ',') { e.preventDefault(); this.addTyped(); }
    });
    // a pick from the datalist replaces the text in one step: add it at once
    this.ingredientInput.addEventListener('input', (e) => { if (e.inputType === 'insertReplacementText' || !e.inputType) this.addTyped(); });
    this.fill();
  }

  async fill() {
    try {
      const v = await api.get('/api/vocabulary');
      const list = (id, items) => this.form.querySelector(id).replaceChildren(...items.map(([value, label]) => h('option', { value, label })));
      list('#infer-tasks', v.tasks.map((t) => [t.label, (t.verb_forms || []).slice(0, 3).join(', ')]));
      list('#infer-ingredient-list', v.ingredients.map((i) => [i.label, TYPE_LABEL[i.type] || i.type]));
      list('#infer-tools', v.tools.filter((t) => t.dimensions).map((t) => [t.label, `${t.dimensions.join(' × ')} m`]));
      list('#infer-containers', v.containers.filter((c) => c.dimensions).map((c) => [c.label, `${c.dimensions.join(' × ')} m`]));
      this.form.dataset.ready = 'true';
    } catch (err) {
      showError('The inference builder could not load the vocabulary.', err);
    }
  }

  addTyped() {
    for (const name of this.ingredientInput.value.split(',')) this.addIngredient(name);
    this.ingredientInput.value = '';
  }

  addIngredient(name) {
    const value = name.trim();
    if (!value || this.ingredients.some((i) => i.toLowerCase() === value.toLowerCase())) return;
    this.ingredients.push(value);
    this.renderChips();
  }

  replaceIngredient(old, value) {
    const i = this.ingredients.indexOf(old);
    if (i < 0) this.ingredients.push(value);
    else this.ingredients.splice(i, 1, value);
    this.ingredients = this.ingredients.filter((x, k) => this.ingredients.findIndex((y) => y.toLowerCase() === x.toLowerCase()) === k);
    this.renderChips();
  }

  renderChips() {
    this.chips.replaceChildren(...this.ingredients.map((name) => h('li', { class: 'chip', 'data-testid': 'infer-ingredient-chip', 'data-value': name },
      name, h('button', { type: 'button', class: 'chip-remove', 'aria-label': `Remove ${name}`, onclick: () => {
        this.ingredients = this.ingredients.filter((i) => i !== name);
        this.renderChips();
        this.ingredientInput.focus();
      } }, '×'))));
  }

  request() {
    this.addTyped(); // text still in the box counts too
    const get = (id) => this.form.querySelector(id).value.trim();
    const body = { task: get('#infer-task'), ingredients: [...this.ingredients] };
    if (get('#infer-tool')) body.tool = get('#infer-tool');
    if (get('#infer-container')) body.container = get('#infer-container');
    if (this.form.querySelector('#infer-hermit').checked) body.reasoner = 'hermit';
    return body;
  }

  async submit() {
    const body = this.request();
    if (!body.ingredients.length) {
      this.result.replaceChildren(h('div', { class: 'refusal', 'data-testid': 'infer-error' }, 'Add at least one ingredient.'));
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

  // Take a suggested name in place of the one the server did not know, and ask again.
  choose(field, input, label) {
    if (field === 'ingredient') this.replaceIngredient(input, label);
    else if (FIELDS[field]) this.form.querySelector(FIELDS[field]).value = label;
    this.submit();
  }

  renderError(err) {
    const title = { no_rule: 'No rule applies. ', unknown_name: 'Unknown name. ', reasoner_failed: 'HermiT did not confirm it. ' }[err.code] || 'Cannot infer. ';
    const box = h('div', { class: 'refusal', role: 'alert', 'data-testid': 'infer-error' }, h('strong', {}, title), err.message);
    if (err.code === 'no_rule' && err.details.supported) {
      box.append(h('div', {}, 'Supported for this task: ', err.details.supported.map((s) => s.map((t) => TYPE_LABEL[t] || t).join(' + ')).join('; '), '.'));
    }
    const suggestions = err.details.suggestions || [];
    if (suggestions.length) {
      box.append(h('div', { class: 'suggestions' }, `Use instead of “${err.details.input}”: `,
        suggestions.map((s) => h('button', { type: 'button', class: 'suggestion', 'data-testid': 'infer-suggestion',
          onclick: () => this.choose(err.details.field, err.details.input, s.label) }, s.label))));
    }
    this.result.replaceChildren(box);
  }

  render(a) {
    const named = (m) => (m ? m.label || m.input : null);
    const fits = a.tool && a.container && a.motions.some((m) => m.feasible !== null);
    const tree = a.task_tree.find((s) => 'tools_that_fit' in s.parameters);
    this.result.replaceChildren(h('div', {},
      h('p', {}, h('strong', {}, a.motions.map((m) => m.label || m.name).join(' → ')), ` for ${a.task.label} with `,
        a.ingredients.map((i) => `${i.label} (${TYPE_LABEL[i.type] || i.type})`).join(', ')),
      fits ? h('p', { class: a.feasible ? 'ok' : 'refusal', 'data-testid': 'infer-fit' }, a.feasible
        ? `The ${named(a.tool)} fits the ${named(a.container)}.`
        : `The ${named(a.tool)} does not fit the ${named(a.container)}: there is no room to make the ${a.motions.filter((m) => m.feasible === false).map((m) => m.label || m.name).join(' and ')}. Choose a narrower tool or a wider container.`) : null,
      tree ? h('p', { 'data-testid': 'infer-tools-fit' }, tree.parameters.tools_that_fit.length
        ? `No tool was named. These tools fit: ${tree.parameters.tools_that_fit.join(', ')}.` : 'No tool was named, and no tool fits.') : null,
      h('p', { class: a.reasoner === 'hermit' ? 'ok' : 'hint', 'data-testid': 'infer-reasoner' }, a.reasoner === 'hermit'
        ? `Checked with the HermiT reasoner: it classifies the task's motion as ${a.motion.label || a.motion.name}, as rule ${a.rule.name} says.`
        : 'Found by looking up the rule (the fast path); tick “check with the HermiT reasoner” to have HermiT confirm it.'),
      h('p', { class: 'hint', 'data-testid': 'infer-rule' }, `Rule ${a.rule.name}: ${a.rule.text}`),
      ...a.warnings.map((w) => h('div', { class: 'warning', 'data-testid': 'infer-warning' }, w)),
      h('div', { class: 'mini-graph', 'data-testid': 'infer-graph', role: 'img', 'aria-label': 'The classes of this inference and how they are linked' }),
      h('table', { 'data-testid': 'infer-motions' },
        h('tr', {}, h('th', {}, 'Motion'), h('th', {}, 'Action radius'), h('th', {}, 'Fits'), h('th', {}, 'Parameters')),
        a.motions.map((m) => h('tr', {}, h('td', {}, m.name), h('td', {}, radiusWords(m.action_radius)),
          h('td', {}, m.feasible === null ? 'not known' : (m.feasible ? 'yes' : 'NO, no room')), h('td', {}, paramWords(m.parameters))))),
      h('table', { 'data-testid': 'task-tree' },
        h('tr', {}, h('th', {}, 'Step'), h('th', {}, 'Action'), h('th', {}, 'Parameters')),
        a.task_tree.map((s) => h('tr', {}, h('td', {}, s.step), h('td', {}, s.action), h('td', {}, paramWords(s.parameters))))),
      h('details', {}, h('summary', {}, 'Why'), h('ul', { 'data-testid': 'infer-explanation' }, a.explanation.map((e) => h('li', {}, e)))),
    ));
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
