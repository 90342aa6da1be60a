"""The plain-Python core: the exception tree, the mixing knowledge base and any-ontology tools; no Flask, no pybullet."""
