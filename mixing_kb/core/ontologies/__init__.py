"""Any OWL ontology: loading in many syntaxes, safe storage, the compact graph, search, queries."""
