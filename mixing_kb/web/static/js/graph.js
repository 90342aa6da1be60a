// The graph view: vis-network with server-computed positions, physics only for small graphs,
// and edges culled to the viewport and drawn in one stroke when there are too many to label.

const PALETTE = ['#4e79a7', '#f28e2b', '#59a14f', '#e15759', '#76b7b2', '#edc948', '#b07aa1', '#ff9da7',
  '#9c755f', '#86bcb6', '#d37295', '#a0cbe8', '#8cd17d', '#f1ce63'];
const FIXED = {
  liquid: '#4e9bd6', semiliquid: '#5fc1b5', powder: '#e0b36a', solid: '#9c6b4e', ingredient: '#b9c4cf',
  task: '#9467bd', container: '#f28e2b', tool: '#59a14f', motion: '#e15759', value: '#dfe3e8',
  expression: '#ffe08a', thing: '#2d3640', individual: '#f7b6d2', property: '#c7c7c7', other: '#9aa5b1',
};
export const SMALL_GRAPH = 400; // up to this many nodes, a short physics run tidies the layout
const LOD_EDGES = 1500; // more visible edges than this: drawn as one thin stroke, no labels or arrows
const NODE_SIZE = 10;
const LOD_NODE_PX = 2.5; // nodes smaller than this on screen (radius): one filled path per colour, no labels

export function groupColours(groups) {
  const colours = {};
  let i = 0;
  for (const name of Object.keys(groups || {})) {
    colours[name] = FIXED[name] || PALETTE[i++ % PALETTE.length];
  }
  return colours;
}

export function visOptions(count, colours, { mini = false } = {}) {
  const big = count > SMALL_GRAPH;
  const groups = {};
  for (const [name, colour] of Object.entries(colours)) {
    groups[name] = { color: { background: colour, border: shade(colour), highlight: { background: colour, border: '#111' } } };
  }
  return {
    autoResize: true,
    groups,
    layout: { improvedLayout: false },
    physics: big ? false : {
      solver: 'barnesHut',
      barnesHut: { gravitationalConstant: -2500, springLength: 90, springConstant: 0.03, avoidOverlap: 0.3 },
      stabilization: { enabled: true, iterations: mini ? 120 : 250, updateInterval: 50, fit: true },
    },
    nodes: {
      shape: 'dot', size: NODE_SIZE, borderWidth: 1,
      font: { size: 14, face: 'system-ui, sans-serif', color: '#1f2933' },
      scaling: { min: 10, max: 10, label: { enabled: true, min: 14, max: 14, drawThreshold: big ? 7 : 3 } },
    },
    edges: {
      smooth: false, width: 1, color: { color: '#9aa5b1', highlight: '#2f6fde', hover: '#2f6fde' },
      font: { size: 11, align: 'middle', color: '#4b5563', strokeWidth: 3, strokeColor: '#ffffff' },
      scaling: { min: 1, max: 1, label: { enabled: true, min: 11, max: 11, drawThreshold: big ? 9 : 6 } },
      arrows: { to: { enabled: false, scaleFactor: 0.5 } },
    },
    interaction: { hover: !big, tooltipDelay: 250, hideEdgesOnDrag: big, hideEdgesOnZoom: big, keyboard: { enabled: true, bindToWindow: false }, multiselect: true },
  };
}

function shade(hex) {
  const n = parseInt(hex.slice(1), 16);
  const f = (c) => Math.max(0, Math.round(c * 0.7));
  return `#${[(n >> 16) & 255, (n >> 8) & 255, n & 255].map((c) => f(c).toString(16).padStart(2, '0')).join('')}`;
}

export function styleData(data) {
  const nodes = data.nodes.map((n) => {
    const node = { ...n };
    if (n.kind === 'expression') { node.shape = 'box'; node.font = { size: 12, face: 'ui-monospace, monospace' }; node.margin = 4; }
    else if (n.kind === 'value' || n.kind === 'datatype') { node.shape = 'box'; node.font = { size: 11 }; node.margin = 3; }
    else if (n.kind === 'thing') { node.shape = 'star'; node.size = 16; }
    else if (n.kind === 'individual') { node.shape = 'diamond'; }
    else if (n.kind === 'property') { node.shape = 'triangle'; }
    if (n.title) node.title = n.title;
    return node;
  });
  const edges = data.edges.map((e) => {
    const edge = { ...e };
    if (e.kind === 'subClassOf' || e.kind === 'implicit' || e.kind === 'equivalentClass') edge.arrows = { to: { enabled: true, scaleFactor: 0.5 } };
    if (e.kind === 'implicit') edge.color = { color: '#c9d1da' };
    if (e.kind === 'restriction') edge.color = { color: '#7d8fa3' };
    return edge;
  });
  return { nodes, edges };
}

// vis-network culls nodes outside the view but draws every edge; on big graphs edges are most of a redraw.
// Zoomed far out, vis-network's per-node drawing (save, arc, fill, stroke, restore, label checks) is most of a
// redraw; nodes a few pixels wide look the same as squares filled in one path per colour.
export function batchNodes(network) {
  const renderer = network.renderer;
  const body = network.body;
  const canvas = network.canvas;
  const drawNodes = renderer._drawNodes;
  renderer._drawNodes = function drawNodesBatched(ctx, alwaysShow = false) {
    const scale = body.view.scale;
    if (alwaysShow || scale * NODE_SIZE >= LOD_NODE_PX) return drawNodes.call(this, ctx, alwaysShow);
    const m = 20;
    const tl = canvas.DOMtoCanvas({ x: -m, y: -m });
    const br = canvas.DOMtoCanvas({ x: canvas.frame.canvas.clientWidth + m, y: canvas.frame.canvas.clientHeight + m });
    const r = Math.max(NODE_SIZE, 1.2 / scale); // never under about a pixel, so no node vanishes
    const byColour = new Map();
    const onTop = [];
    for (const id of body.nodeIndices) {
      const n = body.nodes[id];
      if (n.hover || n.selected) { onTop.push(n); continue; }
      if (n.x < tl.x || n.x > br.x || n.y < tl.y || n.y > br.y) continue;
      const colour = n.options.color.background;
      let xy = byColour.get(colour);
      if (!xy) { xy = []; byColour.set(colour, xy); }
      xy.push(n.x, n.y);
    }
    for (const [colour, xy] of byColour) {
      ctx.beginPath();
      for (let i = 0; i < xy.length; i += 2) ctx.rect(xy[i] - r, xy[i + 1] - r, 2 * r, 2 * r);
      ctx.fillStyle = colour;
      ctx.fill();
    }
    const labels = [];
    for (const n of onTop) {
      const later = n.draw(ctx);
      if (later.drawExternalLabel) labels.push(later.drawExternalLabel);
    }
    return { drawExternalLabels: () => { for (const draw of labels) draw(); } };
  };
}

export function cullEdges(network) {
  const renderer = network.renderer;
  const body = network.body;
  const canvas = network.canvas;
  const view = () => {
    const m = 20;
    const tl = canvas.DOMtoCanvas({ x: -m, y: -m });
    const br = canvas.DOMtoCanvas({ x: canvas.frame.canvas.clientWidth + m, y: canvas.frame.canvas.clientHeight + m });
    return { l: tl.x, t: tl.y, r: br.x, b: br.y };
  };
  const visible = () => {
    const v = view();
    const out = [];
    for (const id of body.edgeIndices) {
      const e = body.edges[id];
      if (!e.connected || !e.from || !e.to || e.options.hidden) continue;
      const x1 = e.from.x; const y1 = e.from.y; const x2 = e.to.x; const y2 = e.to.y;
      if (Math.max(x1, x2) < v.l || Math.min(x1, x2) > v.r || Math.max(y1, y2) < v.t || Math.min(y1, y2) > v.b) continue;
      out.push(e);
    }
    return out;
  };
  renderer._drawEdges = function drawEdges(ctx) {
    const edges = visible();
    this._lod = edges.length > LOD_EDGES;
    if (!this._lod) {
      for (const e of edges) e.draw(ctx);
      return;
    }
    ctx.lineWidth = 1 / body.view.scale;
    ctx.strokeStyle = 'rgba(120,130,145,0.45)';
    ctx.beginPath();
    let segments = 0;
    for (const e of edges) {
      if (e.selected || e.hover) continue;
      ctx.moveTo(e.from.x, e.from.y);
      ctx.lineTo(e.to.x, e.to.y);
      // Chromium rasterises a few hundred segments per stroke much faster than all of them in one path
      if (++segments % 500 === 0) { ctx.stroke(); ctx.beginPath(); }
    }
    ctx.stroke();
    for (const e of edges) if (e.selected || e.hover) e.draw(ctx);
  };
  renderer._drawArrows = function drawArrows(ctx) {
    if (this._lod) return;
    for (const e of visible()) e.drawArrows(ctx);
  };
}

export class GraphView {
  constructor(container, { legend, status, onSelect } = {}) {
    this.container = container;
    this.legendEl = legend;
    this.statusEl = status;
    this.onSelect = onSelect || (() => {});
    this.network = null;
    this.data = null;
    this.metrics = { draws: [] };
  }

  setState(state) {
    this.container.dataset.state = state;
  }

  load(data) {
    this.setState('loading');
    const t0 = performance.now();
    this.metrics = { draws: [], started: t0 };
    if (this.network) { this.network.destroy(); this.network = null; }
    this.data = data;
    this.colours = groupColours(data.groups);
    const styled = styleData(data);
    if (styled.nodes.length <= SMALL_GRAPH) {
      // the server spaces its radial layout for big graphs; started closer, the physics run settles at a readable zoom
      for (const n of styled.nodes) if (typeof n.x === 'number') { n.x *= 0.3; n.y *= 0.3; }
    }
    this.nodes = new vis.DataSet(styled.nodes);
    this.edges = new vis.DataSet(styled.edges);
    const options = visOptions(styled.nodes.length, this.colours);
    this.network = new vis.Network(this.container, { nodes: this.nodes, edges: this.edges }, options);
    cullEdges(this.network);
    if (styled.nodes.length > SMALL_GRAPH) batchNodes(this.network);
    let before = 0;
    this.network.on('beforeDrawing', () => { before = performance.now(); });
    this.network.on('afterDrawing', () => {
      const ms = performance.now() - before;
      this.metrics.draws.push(ms);
      if (this.metrics.draws.length > 50) this.metrics.draws.shift();
      if (!this.metrics.firstDraw) this.metrics.firstDraw = performance.now() - t0;
    });
    this.network.on('click', (params) => {
      if (params.nodes.length) { this.onSelect(params.nodes[0]); return; }
      const near = this.nearestNode(params.pointer.canvas, 5);
      if (near !== null) { this.network.selectNodes([near]); this.onSelect(near); }
    });
    const ready = () => {
      this.metrics.ready = performance.now() - t0;
      this.setState('ready');
    };
    if (options.physics) {
      this.network.once('stabilizationIterationsDone', () => {
        this.network.setOptions({ physics: false });
        this.network.fit();
        ready();
      });
    } else {
      this.network.once('afterDrawing', () => { this.network.fit(); ready(); });
    }
    this.renderLegend(data.groups);
    this.renderStatus(data.stats);
  }

  renderLegend(groups) {
    if (!this.legendEl) return;
    this.legendEl.replaceChildren();
    for (const [name, info] of Object.entries(groups || {})) {
      const row = document.createElement('div');
      row.dataset.group = name;
      row.title = info.iri || info.label;
      const sw = document.createElement('span');
      sw.className = 'swatch';
      sw.style.background = this.colours[name];
      row.append(sw, document.createTextNode(info.label + (info.classes ? ` (${info.classes})` : '')));
      row.addEventListener('click', () => this.selectGroup(name));
      this.legendEl.append(row);
    }
  }

  renderStatus(stats) {
    if (!this.statusEl || !stats) return;
    this.statusEl.textContent = `${stats.classes} classes · ${stats.nodes} nodes · ${stats.edges} edges · ${stats.triples} triples`;
  }

  selectGroup(name) {
    const ids = this.nodes.getIds({ filter: (n) => n.group === name });
    this.network.selectNodes(ids);
  }

  // Zoomed far out a node is a pixel or two wide: a click within a few pixels of one means that node.
  nearestNode(point, px) {
    const scale = this.network.getScale();
    if (scale * NODE_SIZE >= px) return null;
    const positions = this.network.getPositions();
    let best = null;
    let bestD = (px / scale) ** 2;
    for (const id in positions) {
      const d = (positions[id].x - point.x) ** 2 + (positions[id].y - point.y) ** 2;
      if (d < bestD) { bestD = d; best = id; }
    }
    return best;
  }

  neighbours(id) {
    const parents = [];
    const children = [];
    for (const e of this.data.edges) {
      if (e.kind !== 'subClassOf' && e.kind !== 'implicit') continue;
      if (e.from === id) parents.push(e.to);
      if (e.to === id) children.push(e.from);
    }
    return { parents, children };
  }

  focus(id) {
    if (!this.network || !this.nodes.get(id)) return false;
    const { parents, children } = this.neighbours(id);
    this.network.selectNodes([id, ...parents, ...children], true);
    this.network.focus(id, { scale: Math.max(this.network.getScale(), 1.0), animation: { duration: 400, easingFunction: 'easeInOutQuad' } });
    this.focused = id;
    this.onSelect(id);
    return true;
  }

  exportPNG(name) {
    const canvas = this.container.querySelector('canvas');
    const link = document.createElement('a');
    link.download = `${name || 'graph'}.png`;
    link.href = canvas.toDataURL('image/png');
    link.click();
    return link.href;
  }

  exportJSON(name) {
    const positions = this.network.getPositions();
    const nodes = this.data.nodes.map((n) => ({ ...n, x: positions[n.id] ? positions[n.id].x : n.x, y: positions[n.id] ? positions[n.id].y : n.y }));
    const blob = new Blob([JSON.stringify({ nodes, edges: this.data.edges, groups: this.data.groups }, null, 1)], { type: 'application/json' });
    const link = document.createElement('a');
    link.download = `${name || 'graph'}.json`;
    link.href = URL.createObjectURL(blob);
    link.click();
    return blob.size;
  }
}
