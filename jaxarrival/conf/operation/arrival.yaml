# The arrival (the default): the scenario's initial point (10 000 ft, 250 kt) to its final one
# (the glide-slope intercept), docs/model.md. Its numbers are the scenario's and the constraints'.
kind: arrival
threshold_crossing_height_ft: 50.0  # an ANP approach profile (python -m jaxarrival.evaluate procedure=DEFAULT)
                                    # crosses the threshold this high (ECAC Doc 29; the paper's final
                                    # point lies on the 3-degree path from it: docs/model.md)
