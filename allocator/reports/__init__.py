"""The spec for people and other tools: its printed table and CSV, the drawing's UPR bands, the figures."""
