# The randomised tray workspace (python -m pickplace.data.synth look=tray): synthetic frames made to
# look like a phone's view of a parts tray on a desk, for models that must work on real photos.
name: tray                     # logged with every run; picks the hint when the root is missing
root: data/tray                # YOLO dataset root (made on first use if missing, about 40 s)
split: train                   # tray frames with many parts each, every object boxed
scene_split: scenes            # held-apart tray frames for extraction and evaluation
classes: [CAP, RES]            # classifier outputs in order; OTHER (transistors, diodes) is class 2
crops: both                    # each object's label box and its extractor blob
px_per_cm: 40.0                # the frames' median scale (each frame draws its own, 30-60 px/cm)
group_by: none                 # every frame is its own scene: no capture runs
run_gap_s: 60                  # unused with group_by=none
holdout: 0.0                   # share of frames kept out of training
exclude: []                    # image names (stems) left out entirely
negatives: true                # blobs on no label box (tray rim, fingers, leads) are 0 for all classes
exhaustive: all                # every part of every class is boxed in a synthetic frame
label_pad: [0.05, 0.4]        # training crops of label boxes grown by U(min, max) x their size on
                               #   each side: the generator's boxes are exact, people's are loose
                               #   (partscounter's resistor boxes are ~1.5x the body), and a model
                               #   must not learn one framing
audit: null                    # corrections from the studio (pickplace.studio): the frames it lists get its
                               #   boxes and per-frame exhaustive classes; null: the labels as shipped
