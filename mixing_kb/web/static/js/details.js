// The side panel's details of one node, as Protégé describes a class: annotations, hierarchy, axioms in
// Manchester syntax and the axioms of other entities that use it; fetched from /entity.
import { api, enc } from './api.js';
import { h } from './dom.js';

const HINT = 'Click a node, or search, to see its annotations, superclasses, subclasses and where it is used.';
const KINDS = {
  class: 'Class', thing: 'Class', expression: 'Class expression', value: 'Value', datatype: 'Datatype',
  property: 'Property', individual: 'Individual',
};
let seq = 0; // the newest request wins: an older answer arriving late is dropped

export function clearDetails(panel) {
  seq += 1;
  panel.replaceChildren(h('p', { class: 'hint', 'data-testid': 'details-hint' }, HINT));
}

export async function renderDetails(panel, { ontology, id, onFocus }) {
  const mine = ++seq;
  panel.setAttribute('aria-busy', 'true');
  let data;
  try {
    data = await api.get(`/api/ontologies/${enc(ontology)}/entity?id=${enc(id)}`);
  } catch (err) {
    if (mine !== seq) return;
    panel.removeAttribute('aria-busy');
    panel.replaceChildren(h('div', { class: 'details', 'data-testid': 'node-details' },
      h('p', { class: 'hint', role: 'alert' }, `The details could not be loaded: ${err.message}`)));
    return;
  }
  if (mine !== seq) return;
  panel.removeAttribute('aria-busy');
  panel.replaceChildren(view(data, ontology, onFocus));
}

// A link that focuses a node: a real link (it can be opened in a new tab) that the page follows itself.
function link(ontology, onFocus, id, text, testid) {
  return h('a', {
    href: `?ontology=${enc(ontology)}&focus=${enc(id)}`, 'data-id': id, 'data-testid': testid,
    onclick: (e) => {
      if (e.ctrlKey || e.metaKey || e.shiftKey || e.button !== 0) return;
      e.preventDefault();
      onFocus(id);
    },
  }, text);
}

function section(title, testid, items) {
  if (!items.length) return null;
  return [h('h3', {}, title), h('ul', { 'data-testid': testid }, items.map((item) => h('li', {}, item)))];
}

function copyButton(iri) {
  return h('button', {
    type: 'button', class: 'copy', 'data-testid': 'copy-iri', 'aria-label': 'Copy the IRI',
    onclick: async (e) => {
      const button = e.currentTarget;
      try {
        await navigator.clipboard.writeText(iri);
        button.textContent = 'Copied';
      } catch (err) {
        // no clipboard (an insecure page): select the text so that the person can copy it
        const range = document.createRange();
        range.selectNodeContents(button.previousElementSibling);
        getSelection().removeAllRanges();
        getSelection().addRange(range);
        button.textContent = 'Selected';
      }
    },
  }, 'Copy');
}

function annotations(data) {
  if (!data.annotations.length) return null;
  const groups = new Map();
  for (const a of data.annotations) {
    if (!groups.has(a.name)) groups.set(a.name, []);
    groups.get(a.name).push(a);
  }
  const rows = [];
  for (const [name, items] of groups) {
    rows.push(h('dt', {}, name));
    for (const a of items) {
      const value = /^https?:\/\//.test(a.value) && !a.lang
        ? h('a', { href: a.value, rel: 'noopener noreferrer', target: '_blank' }, a.value) : a.value;
      rows.push(h('dd', { 'data-property': a.property }, value, a.lang ? h('span', { class: 'lang' }, ` @${a.lang}`) : null));
    }
  }
  return [h('h3', {}, 'Annotations'), h('dl', { class: 'annotations', 'data-testid': 'node-annotations' }, rows)];
}

function axiomItem(ontology, onFocus, axiom) {
  const text = h('code', { class: 'manchester' }, axiom.manchester);
  if (!axiom.id) return text;
  if (!axiom.id.startsWith('x:') && !axiom.id.startsWith('v:')) return link(ontology, onFocus, axiom.id, axiom.manchester, 'axiom-link');
  return [text, ' ', link(ontology, onFocus, axiom.id, 'show in graph', 'expression-link')];
}

function view(data, ontology, onFocus) {
  const go = (id, text, testid) => link(ontology, onFocus, id, text, testid);
  const comment = data.annotations.find((a) => a.name === 'comment' || a.name === 'definition');
  const anonymous = data.superclasses.filter((s) => !s.id || s.id.startsWith('x:') || s.id.startsWith('v:'));
  const parents = data.parents;
  const out = [
    h('h2', {}, data.kind === 'expression' || data.kind === 'value' ? KINDS[data.kind] : data.label),
  ];
  const anonymousNode = data.kind === 'expression' || data.kind === 'value';
  if (!anonymousNode) out.push(h('p', { class: 'kind', 'data-testid': 'node-kind' }, KINDS[data.kind] || data.kind));
  if (data.iri) {
    out.push(h('div', { class: 'iri-row' }, h('span', { class: 'iri', 'data-testid': 'node-iri' }, data.iri), copyButton(data.iri)));
  }
  if (data.manchester !== null) {
    out.push(h('p', {}, h('code', { class: 'manchester', 'data-testid': 'node-manchester' }, data.manchester)));
  }
  if (data.owner) {
    out.push(h('p', { 'data-testid': 'node-owner' }, 'Part of ', go(data.owner.id, data.owner.label, 'owner-link')));
  }
  if (comment && data.kind !== 'expression') out.push(h('p', { class: 'comment', 'data-testid': 'node-comment' }, comment.value));
  out.push(annotations(data));
  if (data.property) {
    const p = data.property;
    out.push(section('Kind', 'property-kinds', p.kinds));
    out.push(section('Characteristics', 'property-characteristics', p.characteristics));
    out.push(section('Domain', 'property-domain', p.domain.map((d) => h('code', { class: 'manchester' }, d))));
    out.push(section('Range', 'property-range', p.range.map((d) => h('code', { class: 'manchester' }, d))));
    out.push(section('Inverse of', 'property-inverse', p.inverse.map((i) => go(i.id, i.label))));
    out.push(section('Super-properties', 'node-parents', data.parents.map((i) => go(i.id, i.label))));
    out.push(section(`Sub-properties (${data.children.total})`, 'node-children', data.children.items.map((i) => go(i.id, i.label))));
  }
  if (data.kind === 'individual') {
    out.push(section('Types', 'node-types', data.types.map((t) => go(t.id, t.label))));
    out.push(section('Types (expressions)', 'node-restrictions', data.superclasses.map((s) => axiomItem(ontology, onFocus, s))));
    out.push(section('Property assertions', 'node-facts', data.facts.map((f) => [
      h('span', {}, `${f.property.label} `), f.id ? go(f.id, f.value) : h('code', { class: 'manchester' }, f.value)])));
  }
  if (data.kind === 'class' || data.kind === 'thing') {
    out.push(section('Equivalent to', 'node-equivalent', data.equivalent.map((e) => axiomItem(ontology, onFocus, e))));
    out.push(h('h3', {}, 'SubClass of'));
    out.push(h('ul', { 'data-testid': 'node-parents' }, parents.map((p) => h('li', {}, go(p.id, p.label)))));
    out.push(h('ul', { 'data-testid': 'node-restrictions', class: 'expressions' },
      anonymous.map((s) => h('li', {}, axiomItem(ontology, onFocus, s)))));
    const more = data.children.total - data.children.items.length;
    out.push(h('h3', {}, `Subclasses (${data.children.total})`));
    out.push(h('ul', { 'data-testid': 'node-children' }, data.children.items.map((c) => h('li', {}, go(c.id, c.label))),
      more > 0 ? h('li', { class: 'more' }, `… and ${more} more`) : null));
  }
  if (data.used_in.length) {
    const more = data.used_in_total - data.used_in.length;
    out.push(h('h3', {}, data.kind === 'expression' ? 'In the axiom' : `Used in (${data.used_in_total})`));
    out.push(h('ul', { 'data-testid': 'node-used-in', class: 'used-in' }, data.used_in.map((u) => h('li', {},
      u.id ? go(u.id, u.label, 'used-in-link') : null, u.id ? ': ' : null, h('code', { class: 'manchester' }, u.axiom))),
    more > 0 ? h('li', { class: 'more' }, `… and ${more} more`) : null));
  }
  return h('div', { class: 'details', 'data-testid': 'node-details', 'data-id': data.id, 'data-kind': data.kind }, out.flat());
}
