# ex4's fmincg: Polak-Ribiere conjugate gradients with Wolfe line searches (full batch).
name: cg
iters: 400           # line searches per pass (ex4 uses 50-400)
passes: 2            # restarts from the found weights, as the paper's second run
