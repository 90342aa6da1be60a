"""The plain-Python core: the exception tree, the mixing knowledge base, any-ontology tools and the helpers they share (files, cache, workers, namespaces); no Flask, no pybullet."""
