"""``swarmnav figures``: the figures of §4-§5 of Jha et al. (2016), regenerated from seeded runs.

The paper's figures (fig2 to fig9) draw the paper's own surface: they pin ``rbf_smoothing: 0`` whatever the
scenario says (the default is auto); the figures beyond the paper take the scenario as given.

=====================  =====================================================================
file                   what it shows (paper figure)
=====================  =====================================================================
fig2_voronoi.png       frozen network: Voronoi cells by belief, best-neighbour hops (Fig. 2)
fig4_surfaces.png      the robot's imq surface F at four successive waypoints (Fig. 4)
fig5_progress.png      ν_W and the distance to the goal against T (Fig. 5)
fig6_rrt.png           RRT and path of one leg over Gaussian-RBF contours (Fig. 6)
fig7_rrt_obstacles.png the same with circular obstacles (Fig. 7)
fig8_theta.png         ν_W against T for θ = 0.02, 0.2, 0.8 (Fig. 8)
fig9_ml_paths.png      maximum-likely paths under localisation noise d, beside d = 0 (Fig. 9)
smoothing_density.png  path ratio and decision time against density, rbf_smoothing 0 / 0.01 /
                       auto (beyond the paper; from the sweeps' CSVs in docs/sweeps)
shadows_network.png    beyond the paper: one mission among discs, radio through them and blocked by them
fig_tracking.png       noisy motion: open loop beside Kanayama's closed-loop tracker (beyond the paper)
insiders_robust.png    success and path ratio with careful insiders, robust or not (docs/sweeps)
ros_scaling.png        ROS discovery and lockstep epoch against N, per protocol, beside the floor (docs/sweeps)
ros_ratio.png          N = 150 authenticated lockstep epoch beside its String floor, run by run (docs/sweeps)
ros_realtime.png       ROS at 10 Hz: success and missed tx against N, from a --transport ros sweep (docs/sweeps)
=====================  =====================================================================

Modules: :mod:`.analyses` (what each figure shows, computed; :func:`make_figures`), :mod:`.insiders`
(the careful-insiders table and figure, from the sweep CSVs), :mod:`.scaling` (the ROS scaling figure, from
the bench's rows), :mod:`.ratio` (the N = 150 ratio figure, from the bench's rows), :mod:`.network`
(Fig. 2's frozen network), :mod:`.missions` (the missions behind Figs. 4-9, their plan calls recorded),
:mod:`.drawing` (matplotlib), :mod:`.smoothing` (the density figure of ``rbf_smoothing``), :mod:`.cli` (the
subcommand).
"""

__all__ = ["FIGURES"]

#: Every figure ``swarmnav figures`` draws, in the order it draws them (``--only`` names some of them).
FIGURES = ("fig2_voronoi", "fig4_surfaces", "fig5_progress", "fig6_rrt", "fig7_rrt_obstacles",
           "fig8_theta", "fig9_ml_paths", "fig_tracking", "smoothing_density", "shadows_network", "targets_k",
           "targets_speed", "insiders_robust", "ros_scaling", "ros_ratio", "ros_realtime")
