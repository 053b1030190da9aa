# Several datasets trained as one classifier: the real partscounter photos and the synthetic tray
# frames in one command, `python -m pickplace.train data=mix`.
#
# Each set is a whole data config under data.sets.<set> and keeps its own crop settings (root,
# split, crops, px_per_cm, negatives, exhaustive, group_by, holdout, exclude, audit):
#   data.sets.real.holdout=0.2              a setting of one set
#   data.sets.tray.root=PATH                another root for a set
#   ~data.sets.tray                         drop a set (e.g. where the real photos are all you have)
#   +data@data.sets.NAME=OPTION             add a set, OPTION a file of configs/data/ (yolo also
#                                           needs data.sets.NAME.root=PATH)
#   data@data.sets.tray=synthetic           another dataset in a set's place
# Folds keep groups whole within each set: capture runs where it says group_by=run, else each
# image's crops (a frame's label box and blob stay together); no group spans two sets.
# Holdout is per set: a set's holdout keeps its own frames out (whole capture runs with
# group_by=run) and the run folder lists them in holdout_<set>.txt, for
#   predict/evaluate source=<that set's root> only=<run>/holdout_<set>.txt
# (no holdout.txt: names from two roots in one list could pick the wrong frames).
# export writes the FIRST set's px_per_cm into pickplace.json's workspace: list first the set
# whose photos the model will meet (here the real ones).
defaults:
  - /data@sets.real: partscounter   # data.sets.real: real photos of a parts tray (not shipped)
  - /data@sets.tray: tray           # data.sets.tray: synthetic frames made to look like them
  - _self_

name: mix                      # logged with every run and in its folder's name
classes: [CAP, RES]            # classifier outputs in order; every set must list these, in this order
