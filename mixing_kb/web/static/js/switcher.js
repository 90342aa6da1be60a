// The ontology switcher: the select of loaded ontologies, "Load ontology…" and deleting an upload.
import { api, enc, upload } from './api.js';
import { clearError, progress, showError } from './dom.js';

export const BUNDLED = 'mixing';

const UPLOAD_ERRORS = {
  unsupported_format: 'Unsupported file type.',
  parse_error: 'The ontology could not be parsed.',
  unsafe_input: 'The file was refused.',
  too_large: 'The file is too large.',
};

export class OntologySwitcher {
  // onSwitch(id) draws the chosen ontology; current() says which one is drawn.
  constructor({ select, uploadButton, input, deleteButton, onSwitch, current }) {
    this.select = select;
    this.input = input;
    this.deleteButton = deleteButton;
    this.onSwitch = onSwitch;
    this.current = current;
    this.ontologies = [];
    select.addEventListener('change', () => { this.showDelete(); onSwitch(select.value); });
    uploadButton.addEventListener('click', () => input.click());
    input.addEventListener('change', () => this.uploadChosen());
    deleteButton.addEventListener('click', () => this.deleteSelected());
  }

  // The list this session may see: the bundled ontology and its own uploads.
  async refresh(selected) {
    try {
      const data = await api.get('/api/ontologies');
      this.ontologies = data.ontologies || data;
    } catch (err) {
      showError('The list of ontologies could not be loaded.', err);
      return;
    }
    this.select.replaceChildren(...this.ontologies.map((o) => {
      const opt = document.createElement('option');
      opt.value = o.id;
      opt.textContent = `${o.name || o.id} (${o.stats ? o.stats.classes : '?'} classes)`;
      return opt;
    }));
    this.select.value = selected || this.current();
    this.showDelete();
  }

  record(id) {
    return this.ontologies.find((o) => o.id === id);
  }

  showDelete() {
    const record = this.record(this.select.value);
    this.deleteButton.hidden = !record || record.id === BUNDLED;
    if (record) this.deleteButton.setAttribute('aria-label', `Delete the uploaded ontology ${record.name || record.id}`);
  }

  async uploadChosen() {
    const file = this.input.files[0];
    if (!file) return;
    clearError();
    progress(0, `Uploading ${file.name}…`);
    try {
      const record = await upload(file, (f) => progress(f * 0.5, f < 1 ? `Uploading ${file.name}… ${Math.round(f * 100)}%` : `Reading ${file.name}…`));
      progress(0.75, `Drawing ${record.name} (${record.stats.classes} classes)…`);
      await this.refresh(record.id);
      await this.onSwitch(record.id);
      progress(null);
    } catch (err) {
      progress(null);
      const code = err.status === 413 ? 'too_large' : err.code;
      showError(UPLOAD_ERRORS[code] || 'The ontology could not be loaded.', err);
    } finally {
      this.input.value = '';
    }
  }

  async deleteSelected() {
    const record = this.record(this.select.value);
    if (!record || record.id === BUNDLED) return;
    const name = record.name || record.id;
    if (!window.confirm(`Delete the uploaded ontology “${name}” from the server? This cannot be undone.`)) return;
    clearError();
    try {
      await api.del(`/api/ontologies/${enc(record.id)}`);
    } catch (err) {
      // someone else deleted it already: it is gone all the same
      if (err.code !== 'ontology_not_found') {
        showError(err.code === 'not_owner' ? 'Only the session that uploaded this ontology can delete it.'
          : 'The ontology could not be deleted.', err);
        return;
      }
    }
    const drawn = this.current() === record.id;
    await this.refresh(drawn ? BUNDLED : this.current());
    if (drawn) await this.onSwitch(BUNDLED);
    this.select.focus(); // the delete button is hidden now; keep the keyboard user's place
  }
}
