"""Figures (matplotlib, Agg backend). Physics modules never import this package."""
