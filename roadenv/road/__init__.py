"""Road models: ISO 8608 spectra and four-wheel coherent random roads (seed paper, sections 2-6)."""
