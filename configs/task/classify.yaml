# The paper's task: classify crops cut from the frames (the default; every other setting as before).
name: classify
