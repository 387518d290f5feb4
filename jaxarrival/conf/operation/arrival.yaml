# The arrival (the default): the scenario's initial point (10 000 ft, 250 kt) to its final one
# (the glide-slope intercept), docs/model.md. Its numbers are the scenario's and the constraints'.
kind: arrival
