// The side panel's details of one node: IRI, comment, parents, children, restrictions.
import { h } from './dom.js';

export function renderDetails(panel, graph, id, onFocus) {
  const data = graph.data;
  const node = data.nodes.find((n) => n.id === id);
  if (!node) return;
  const byId = new Map(data.nodes.map((n) => [n.id, n]));
  const link = (nid) => {
    const n = byId.get(nid);
    return h('a', { href: '#', onclick: (e) => { e.preventDefault(); onFocus(nid); }, 'data-id': nid }, n ? n.label : nid);
  };
  const parents = [];
  const children = [];
  const restrictions = [];
  for (const e of data.edges) {
    if ((e.kind === 'subClassOf' || e.kind === 'implicit') && e.from === id) parents.push(e.to);
    else if ((e.kind === 'subClassOf' || e.kind === 'implicit') && e.to === id) children.push(e.from);
    else if (e.from === id && e.kind !== 'subClassOf') restrictions.push(e);
  }
  const title = (node.title || '').split('\n');
  const comment = title.length > 2 ? title.slice(2).join('\n') : null;
  panel.replaceChildren(h('div', { class: 'details', 'data-testid': 'node-details' },
    h('h2', {}, node.label),
    node.iri ? h('div', { class: 'iri', 'data-testid': 'node-iri' }, node.iri) : h('div', { class: 'iri' }, node.kind),
    comment ? h('p', { 'data-testid': 'node-comment' }, comment) : null,
    h('h3', {}, `Parents (${parents.length})`),
    h('ul', { 'data-testid': 'node-parents' }, parents.map((p) => h('li', {}, link(p)))),
    h('h3', {}, `Children (${children.length})`),
    h('ul', { 'data-testid': 'node-children' }, children.slice(0, 200).map((c) => h('li', {}, link(c))),
      children.length > 200 ? h('li', {}, `… and ${children.length - 200} more`) : null),
    h('h3', {}, `Restrictions and expressions (${restrictions.length})`),
    h('ul', { 'data-testid': 'node-restrictions' }, restrictions.map((e) => h('li', {},
      `${e.label || e.kind} `, link(e.to)))),
  ));
}
