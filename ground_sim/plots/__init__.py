"""Figures of guidance solutions, closed-loop flights and Monte Carlo campaigns (PNG, no pyplot state)."""
