"""One module per Meta-World v3 task family."""
