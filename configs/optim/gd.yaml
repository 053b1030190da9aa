# The paper: full-batch gradient descent, rate 0.1, 20000 iterations, then 20000 more from there.
name: gd
lr: 0.1              # the paper's "learning rate"
iters: 20000         # iterations per pass
passes: 2            # the paper reruns from the found weights once: 2 passes = 40000 steps in all
