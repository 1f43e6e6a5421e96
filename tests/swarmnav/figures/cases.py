"""Settings shared by the figures tests."""

# A lighter mission than the paper's (fewer RRT iterations, shorter budget); still reaches the target.
REDUCED = ["plan_iterations=1500", "max_epochs=400"]
