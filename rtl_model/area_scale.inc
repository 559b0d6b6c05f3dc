/* area_scale.inc: each unit's area calibration {arrays, rest} (area.h), written by
 * `python -m pyharness.synth fit --write` from rtl_model/area_calibration.json. */
    {0.0, 0.0}, /* input */
    {0.0, 0.0}, /* setup */
    {0.0, 0.0}, /* recip */
    {0.0, 0.0}, /* edge_walk */
    {0.0, 0.0}, /* span_dda */
    {0.0, 0.0}, /* normalise */
    {0.0, 0.0}, /* shader */
    {0.0, 0.0}, /* power */
    {0.0, 0.0}, /* depth */
    {0.0, 0.0}, /* output */
