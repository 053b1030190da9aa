# @package _global_
# look=tray: a phone's view of a translucent parts tray on a desk, randomised per frame (domain
# randomisation, Tobin et al. 2017), for models that must work on real tray photos. Each frame is
# a scene: `train` frames teach (every part boxed), `scenes` frames test. The counts below replace
# the paper look's, and the dataset goes to its own folder.
out: data/tray               # not data/synthetic: the paper's default dataset stays as it is
n_train: 160                 # split 'train': tray frames of look.train_objects CAP/RES parts each
n_train_other: 0             # frames of OTHER parts only (3 x distractors_per_scene each)
n_scenes: 32                 # split 'scenes': tray frames for extraction and evaluation
n_scene_objects: 640         # CAP + RES over all scenes (~20 a frame, as on the real tray)
distractors_per_scene: 4     # transistors and diodes (OTHER) in every frame, train and scenes
touch_share: 0.15            # share of parts placed against a neighbour (touching or piled)
gap_cm: 0.1                  # least gap between bodies that are not meant to touch
px_per_cm: 40.0              # nominal scale (what data=tray tells the extractor); frames vary

look:
  name: tray                 # which look (configs/look/)
  image_px: [1280, 720]      # frame width, height: the phone video of the real tray
  scale_px_per_cm: [30, 60]  # each frame's scale at its centre, uniform in [min, max]
  tilt_deg: 10.0             # camera tilt, uniform in [0, tilt_deg] towards a random side; boxes
                             #   and cm centres stay exact (meta keeps each frame's cm_to_px)
  size_spread: 0.15          # every part scaled by U(1 - s, 1 + s)
  lead_len_cm: [1.0, 4.0]    # lead length beyond the body: real parts keep their long leads
  lead_w_cm: 0.05            # lead thickness (0.5 mm wire)
  lead_kink_deg: 35.0        # each lead bends by up to this much part-way along (handled parts)
  blue_resistor_share: 0.35  # share of blue 5-band resistors; the rest beige 4-band
  resistor_saturation: [1.0, 1.0]  # a beige body's colour saturation, a share of the paper
                             #   look's drawn in [min, max]; [1, 1]: as drawn (no draw at all)
  cap_kinds: [0.75, 0.15, 0.1]  # capacitors: electrolytic lying, standing, ceramic disc (shares)
  train_objects: [8, 28]     # CAP + RES parts per train frame, uniform in [min, max]
  pile_depth: [0.5, 1.0]     # a touching part's distance, in mean radii: < 0.8 piles bodies
  desk_wood_share: 0.3       # share of wooden desks; the rest dark grey to blue-black
  desk_clutter_share: 0.4    # share of frames with a dark object on the desk beside the tray
  tray_cm: [18.0, 26.0]      # tray width in cm (height 0.6-0.72 of it); its centre is drawn
                             #   off the frame's, so part of the frame is desk
  tray_rim_cm: [0.8, 1.6]    # width of the tray's sloping rim, with glints along its edges
  scratches: [5, 30]         # thin scratches on the tray floor per frame (they look like leads)
  reflections: [0, 3]        # soft glare patches from the room's lights per frame
  hand_share: 0.5            # share of frames with fingertips at one edge (never over a body)
  fingers: [1, 3]            # fingertips when a hand is there
  shadow: [0.15, 0.45]       # darkening under a part's shadow
  shadow_offset_px: [2, 9]   # how far the one light casts shadows, image px
  shadow_blur_px: [1.5, 5]   # shadow softness (Gaussian sigma), image px
  white_balance: [0.94, 1.06]  # per-channel gain (a phone's auto white balance)
  exposure: [0.85, 1.25]     # overall gain (auto exposure)
  vignette: 0.3              # darkening towards the corners, at most
  focus_blur: [0.4, 1.2]     # Gaussian sigma of defocus, px
  motion_blur_share: 0.25    # share of frames smeared by a moving hand or camera
  motion_blur_px: [2, 9]     # length of that smear, px
  noise: [1.5, 4.0]          # read noise sigma, grey levels
  shot_noise: 0.02           # noise variance per grey level of signal (brighter is noisier)
  jpeg_quality: [55, 90]     # phone video JPEG quality range
  classes: null              # which part kinds are which class: {class: [kind, ...]}, every kind left
                             #   out OTHER, e.g. {CAP: [electrolytic_lying, electrolytic_standing,
                             #   ceramic], RES: [resistor], DIODE: [diode]}; null: CAP, RES, OTHER
                             #   (transistor, diode). Kinds: resistor, electrolytic_lying,
                             #   electrolytic_standing, ceramic, transistor, diode
  kinds: null                # every part drawn from these kinds by share, whatever its class: {kind:
                             #   share}, e.g. {diode: 1} for frames of diodes only; null: CAP and RES
                             #   by each frame's share, plus the distractors (transistors, diodes)
