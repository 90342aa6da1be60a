"""The plain-Python core: errors, the knowledge base, any-ontology tools and shared helpers; no Flask, no pybullet."""
