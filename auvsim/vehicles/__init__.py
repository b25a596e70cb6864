"""Vehicle files: the loader for models_xml/<name>/<name>.xml (shipped or by path) and its checks."""
