// What the graph's filters hide: edges by kind, nodes by depth from the root of the view and by degree.

export const EDGE_KINDS = [
  ['subclass', 'subclass'], ['equivalence', 'equivalence'], ['some', 'some'], ['only', 'only'], ['value', 'value'],
  ['cardinality', 'cardinality'], ['expression', 'expressions'], ['individual', 'individuals'], ['property', 'properties'],
];

const HIERARCHY = new Set(['subClassOf', 'implicit']);
const NAMED = new Set(['class', 'thing', 'individual', 'property']);

/** The filter kind of an edge: its kind, and for a restriction which restriction it is. */
export function edgeKind(edge) {
  switch (edge.kind) {
    case 'subClassOf': case 'implicit': return 'subclass';
    case 'equivalentClass': return 'equivalence';
    case 'operand': return 'expression';
    case 'type': return 'individual';
    case 'subPropertyOf': case 'domain': case 'range': return 'property';
    case 'restriction': {
      const words = (edge.label || '').split(/\s+/);
      if (words.includes('only')) return 'only';
      if (words.includes('value')) return 'value';
      if (words.includes('min') || words.includes('max') || words.includes('exactly')) return 'cardinality';
      return 'some';
    }
    default: return edge.kind === 'type' ? 'individual' : 'expression';
  }
}

export function defaultFilters() {
  return { kinds: new Set(EDGE_KINDS.map(([k]) => k)), maxDepth: null, minDegree: 0, hideLabels: false };
}

/** Depth of every node from the roots of the drawn hierarchy (nodes without a parent), then along other edges. */
export function depths(nodes, edges) {
  const parents = new Map();
  const children = new Map();
  const others = new Map();
  const push = (m, k, v) => { let l = m.get(k); if (!l) { l = []; m.set(k, l); } l.push(v); };
  for (const e of edges) {
    if (HIERARCHY.has(e.kind)) { push(parents, e.from, e.to); push(children, e.to, e.from); }
    else { push(others, e.from, e.to); push(others, e.to, e.from); }
  }
  const depth = new Map();
  let frontier = [];
  for (const n of nodes) if ((n.kind === 'class' || n.kind === 'thing') && !parents.has(n.id)) { depth.set(n.id, 0); frontier.push(n.id); }
  const spread = (links) => {
    while (frontier.length) {
      const next = [];
      for (const id of frontier) {
        for (const m of links.get(id) || []) if (!depth.has(m)) { depth.set(m, depth.get(id) + 1); next.push(m); }
      }
      frontier = next;
    }
  };
  spread(children);
  frontier = [...depth.keys()];
  spread(others);
  return depth;
}

/** The ids of the nodes and edges the filters hide; keep (the focus) is never hidden. */
export function hidden(nodes, edges, filters, keep = null) {
  const hideEdges = new Set();
  const hideNodes = new Set();
  for (const e of edges) if (!filters.kinds.has(edgeKind(e))) hideEdges.add(e.id);
  for (const n of nodes) {
    if ((n.kind === 'individual' && !filters.kinds.has('individual')) || (n.kind === 'property' && !filters.kinds.has('property'))) hideNodes.add(n.id);
  }
  if (filters.maxDepth !== null) {
    const depth = depths(nodes, edges);
    for (const n of nodes) if ((depth.get(n.id) ?? Infinity) > filters.maxDepth) hideNodes.add(n.id);
  }
  const degree = new Map();
  for (const e of edges) {
    if (hideEdges.has(e.id) || hideNodes.has(e.from) || hideNodes.has(e.to)) continue;
    degree.set(e.from, (degree.get(e.from) || 0) + 1);
    degree.set(e.to, (degree.get(e.to) || 0) + 1);
  }
  for (const n of nodes) {
    const d = degree.get(n.id) || 0;
    if (d < filters.minDegree) hideNodes.add(n.id);
    // an expression or value is only readable with its edges: without any, it goes too
    else if (d === 0 && !NAMED.has(n.kind) && hideEdges.size) hideNodes.add(n.id);
  }
  if (keep !== null) hideNodes.delete(keep);
  for (const e of edges) if (hideNodes.has(e.from) || hideNodes.has(e.to)) hideEdges.add(e.id);
  return { nodes: hideNodes, edges: hideEdges };
}

/** The filter controls: edge kinds, depth, degree, edge labels; onChange(filters) after each change. */
export class FilterControls {
  constructor(el, { onChange }) {
    this.filters = defaultFilters();
    this.onChange = onChange;
    const kinds = document.createElement('fieldset');
    kinds.className = 'edge-filter';
    kinds.dataset.testid = 'edge-filter';
    const legend = document.createElement('legend');
    legend.textContent = 'Edges';
    kinds.append(legend);
    for (const [kind, label] of EDGE_KINDS) {
      const box = document.createElement('input');
      box.type = 'checkbox';
      box.checked = true;
      box.value = kind;
      box.id = `edge-kind-${kind}`;
      box.dataset.kind = kind;
      box.addEventListener('change', () => {
        if (box.checked) this.filters.kinds.add(kind); else this.filters.kinds.delete(kind);
        this.onChange(this.filters);
      });
      const lab = document.createElement('label');
      lab.htmlFor = box.id;
      lab.textContent = label;
      kinds.append(h('span', 'check', box, lab));
    }
    this.depth = number('depth-filter', 'Depth ≤', 'all', 0, (v) => { this.filters.maxDepth = v; this.onChange(this.filters); });
    this.degree = number('degree-filter', 'Degree ≥', '0', 0, (v) => { this.filters.minDegree = v || 0; this.onChange(this.filters); });
    const labels = document.createElement('input');
    labels.type = 'checkbox';
    labels.id = 'hide-edge-labels';
    labels.dataset.testid = 'hide-edge-labels';
    labels.addEventListener('change', () => { this.filters.hideLabels = labels.checked; this.onChange(this.filters); });
    const labLabel = document.createElement('label');
    labLabel.htmlFor = labels.id;
    labLabel.textContent = 'hide edge labels';
    el.append(this.depth.wrap, this.degree.wrap, h('span', 'check', labels, labLabel), kinds);
  }
}

function h(tag, cls, ...children) {
  const el = document.createElement(tag);
  el.className = cls;
  el.append(...children);
  return el;
}

function number(testid, text, placeholder, min, onValue) {
  const input = document.createElement('input');
  input.type = 'number';
  input.min = String(min);
  input.max = '99';
  input.id = testid;
  input.placeholder = placeholder;
  input.dataset.testid = testid;
  input.addEventListener('input', () => {
    const v = input.value === '' ? null : Math.max(min, Math.floor(Number(input.value)));
    onValue(Number.isFinite(v) ? v : null);
  });
  const label = document.createElement('label');
  label.htmlFor = input.id;
  label.textContent = text;
  return { input, wrap: h('span', 'number', label, input) };
}
