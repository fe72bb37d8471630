# opacity
0 0
100 0.5
255 1
# colour
0 1 0 0
255 0 0 1
