# @package _global_
# look=paper (the default): single parts and scenes on the paper's white sheet, as they were.
look:                        # how parts and photos look
  name: paper                # which look (configs/look/)
  size_spread: 0.15          # every part scaled by U(1 - s, 1 + s)
  lead_len_cm: [0.3, 1.2]    # lead length beyond the body, uniform in [min, max]
  lead_w_cm: 0.05            # lead thickness (0.5 mm wire)
  blue_resistor_share: 0.4   # share of blue 5-band (1 %) resistors; the rest beige 4-band
  shadow: 0.35               # darkening under a part's soft shadow, 0 = none
  lighting: 0.12             # strength of the lighting gradient across the frame
  noise: [1.5, 3.5]          # sensor noise sigma range, grey levels
  blur: [0.35, 0.8]          # Gaussian blur sigma range, px
  jpeg_quality: [80, 95]     # JPEG quality range
  tilt_deg: 0.0              # scenes: camera tilt, uniform in [0, tilt_deg] towards a random side
                             #   (a true perspective); above 0 the sheet lies on a desk in a larger
                             #   frame and meta keeps each frame's cm_to_px, as look=tray's
  classes: null              # which part kinds are which class: {class: [kind, ...]}, every kind left
                             #   out OTHER, e.g. {CAP: [electrolytic_lying, electrolytic_standing,
                             #   ceramic], RES: [resistor], DIODE: [diode]}; null: CAP, RES, OTHER
                             #   (transistor, diode). Kinds: resistor, electrolytic_lying,
                             #   electrolytic_standing, ceramic, transistor, diode
  kinds: null                # every part drawn from these kinds by share, whatever its class: {kind:
                             #   share}, e.g. {diode: 1} for frames of diodes only; null: CAP and RES
                             #   by each frame's share, plus the distractors (transistors, diodes)

