"""Motion trajectories and the headless PyBullet simulation of an inferred task tree."""
