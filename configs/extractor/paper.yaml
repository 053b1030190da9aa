# The paper's section III pipeline with MATLAB R2012b's defaults (pickplace/vision/paper.py).
name: paper              # gray -> Otsu binary -> Canny -> dilate -> fill holes -> 8-connected blobs
canny_input: binary      # binary: Canny on the Otsu image, the paper's order | gray: on the grey image
canny: matlab            # matlab: edge(I,'canny') exactly | fast: OpenCV with the same threshold rule
sigma: 1.4142135623730951  # Gaussian sigma (the paper's 1.41 gives MATLAB's sqrt(2) filter)
dilate: [3, 3]           # strel('rectangle', [rows cols]) of the dilation
min_area_px: 150         # filled blobs smaller than this (px) are specks, dropped
max_area_frac: 0.5       # blobs whose box covers more of the frame than this are not parts
gray_weights: matlab     # rgb2gray weights: matlab (0.298936...) | paper (eq. 3's 0.2989/0.5870/0.1140)
