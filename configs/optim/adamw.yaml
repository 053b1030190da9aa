# AdamW with warm-up and cosine decay over a fixed number of batches: heatnet's optimiser (task=detect).
name: adamw
lr: 0.003            # peak step size
weight_decay: 0.0001 # decoupled weight decay
steps: 3000          # batches of random crops (train prints how long they took)
warmup: 100          # steps of linear warm-up from 0
batch: 16            # crops per step
