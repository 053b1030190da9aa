# L-BFGS with a strong-Wolfe line search (torch.optim.LBFGS), full batch.
name: lbfgs
iters: 500           # iterations per pass
passes: 1            # restarts from the found weights (history cleared)
history: 20          # curvature pairs kept
line_search: 25      # most cost evaluations of one iteration's strong-Wolfe line search
