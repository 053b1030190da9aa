# The paper's 400-H-K sigmoid network (pickplace/models/mlp.py); H is the top-level `hidden`.
name: mlp
init: ex4        # ex4: uniform in +-0.12 (the exercise the paper follows) | torch: Linear's default
