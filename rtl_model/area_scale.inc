/* area_scale.inc: each unit's area calibration {arrays, rest} (area.h), written by
 * `python -m pyharness.synth fit --write` from rtl_model/area_calibration.json. */
    {0.0, 0.0}, /* input: no RTL */
    {0.0, 0.0}, /* setup: no RTL */
    {0.7415, 0.7543}, /* recip */
    {0.0, 0.0}, /* edge_walk: no RTL */
    {0.9512, 0.5785}, /* span_dda */
    {1.1560, 0.5136}, /* normalise */
    {0.9880, 1.0960}, /* shader */
    {0.8040, 1.0996}, /* power */
    {0.8824, 0.8824}, /* depth */
    {0.7897, 0.7897}, /* output */
    {0.0, 0.0}, /* persp: no RTL */
