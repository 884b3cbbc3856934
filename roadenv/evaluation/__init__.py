"""The evaluation harness: every agent on the same roads, tables with confidence intervals."""
