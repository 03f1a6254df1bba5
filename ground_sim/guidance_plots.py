"""Guidance plots (``rlv solve``, ``rlv cases``): kept as an import path; the figures live in
:mod:`ground_sim.plots.guidance`."""
from ground_sim.plots.guidance import (cases_figures, gimbal_angle_deg, plot_cases, plot_guidance_solution,
                                       solution_figures, tilt_angle_deg)

__all__ = ["plot_guidance_solution", "plot_cases", "solution_figures", "cases_figures", "tilt_angle_deg",
           "gimbal_angle_deg"]
