# underfoot/Terrain: one classified window, as `underfoot ros` publishes it on ~terrain
# (docs/ros.md). The same numbers as a window line of `underfoot stream` (docs/stream.md).
# header.stamp: the time of the window's last sample (the messages' stamps, or their receive times,
# as the recipe's streams say); header.frame_id: the recipe's name.
std_msgs/Header header
uint64 window            # window number from the clock's start
float64 start_s          # time of the window's first and last clock samples (seconds)
float64 end_s
string view              # the model view that classified it ("full", or "required" when an optional stream is silent)
string label             # the classifier's answer for this window
string smoothed_label    # after the recipe's [smoothing]: the label to act on
string[] classes         # every class of the model, in its order
float64[] probabilities  # per class, this window
float64[] smoothed       # per class, after smoothing
bool has_p_value         # false for a model without an unknown calibration (then p_value is NaN)
float64 p_value          # split-conformal p-value of the unknown score (docs/open_set.md)
bool unknown             # p_value below the model's alpha: ground the model has never seen
float64 latency_us       # from the message that completed the window to this publication
