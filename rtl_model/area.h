/* area.h: what hardware each unit instantiates, and an area estimate in gate equivalents.
 *
 * Each unit lists its components (adders, multipliers, registers, ROM and RAM bits, dividers)
 * with their widths, derived from the design point and from which datapaths the stream needs
 * (presence.h); the area follows from these lists by the formulas below, so a reader can
 * count the hardware and check the estimate from the same description. A unit the stream does
 * not need is not instantiated: no components, no area, and a reason.
 *
 * Gate equivalents (GE, one 2-input NAND). The per-bit figures are what the project's Yosys flow
 * (pyharness/synth.py: synth, abc -g cmos2; NAND and NOR 1 GE, NOT 2/3, D flip-flop 17/3) gives
 * for each component alone, registered, at 16 to 64 bits:
 *   adder / subtractor, n bits        12 n
 *   incrementer (a carry in), n bits  4.5 n
 *   comparator, n bits                6.2 n
 *   range check against a constant    2 n
 *   register, n bits                  8.67 n   (D flip-flop with enable)
 *   2:1 multiplexer, n bits           3 n
 *   multiplier, a x b bits            12.5 a b (array; a squarer costs the same)
 *   array divider, a over b bits      7.2 a b  (combinational, a row per quotient bit)
 *   shifter, a bits over b positions  3 a ceil(log2 b)
 *   restoring divider, a-bit quotient over b-bit operands: 12 b + 8.67 (a + b) (one subtractor,
 *                                     the quotient and remainder registers; a bit per cycle)
 *   ROM, per bit                      1        (a constant table as logic)
 *   RAM, per bit                      12       (a register file loaded per material)
 * A unit with RTL (rtl_model/verilog/) scales these by two factors of its own, one for its
 * arrays (multipliers, array dividers, shifters) and one for the rest, which bring its sum to
 * Yosys's over the calibration points (rtl_model/area_calibration.json; `python -m
 * pyharness.synth fit` derives them, tests/test_synth.py holds every unit within 15 % and every
 * chip within 10 %, docs/rtl.md has the table). Setup and the edge walker have no RTL: their
 * figures are the components' alone, uncalibrated.
 */
#ifndef SPANFX_AREA_H
#define SPANFX_AREA_H

#include <stdint.h>

#include "counters.h"
#include "design.h"
#include "presence.h"

/* GE per bit (per bit product for multipliers and array dividers, per bit and stage for shifters) */
#define SPANFX_GE_ADDER 12.0
#define SPANFX_GE_INCREMENTER 4.5
#define SPANFX_GE_COMPARATOR 6.2
#define SPANFX_GE_REGISTER 8.67
#define SPANFX_GE_MUX 3.0
#define SPANFX_GE_MULTIPLIER 12.5
#define SPANFX_GE_ROM 1.0
#define SPANFX_GE_RAM 12.0
#define SPANFX_GE_SHIFTER 3.0
#define SPANFX_GE_ARRAY_DIVIDER 7.2
#define SPANFX_GE_RANGE_CHECK 2.0

typedef enum spanfx_part_kind {
    SPANFX_PART_ADDER = 0,
    SPANFX_PART_COMPARATOR,
    SPANFX_PART_REGISTER,
    SPANFX_PART_MUX,
    SPANFX_PART_MULTIPLIER,
    SPANFX_PART_DIVIDER,
    SPANFX_PART_ROM,
    SPANFX_PART_RAM,
    SPANFX_PART_SHIFTER,          /* a bits shifted by a variable amount over b positions */
    SPANFX_PART_ARRAY_DIVIDER,    /* combinational: a quotient bits over a b-bit divisor */
    SPANFX_PART_RANGE_CHECK,      /* an a-bit value against a constant bound */
    SPANFX_PART_INCREMENTER,      /* an a-bit value plus a carry in */
    SPANFX_PART_KINDS
} spanfx_part_kind;

typedef struct spanfx_part {
    int unit;          /* spanfx_unit */
    int kind;          /* spanfx_part_kind */
    int count;
    int a, b;          /* widths: bits (a x b for multipliers, quotient a over operands b for
                        * dividers; bits in a for ROM and RAM) */
    const char *what;  /* its role, e.g. "gradient multiplier" */
} spanfx_part;


#define SPANFX_MAX_PARTS 96

/* Lists the parts of every present unit into parts (SPANFX_MAX_PARTS); returns their number. */
int spanfx_area_parts(const spanfx_design *d, const spanfx_presence *p, spanfx_part *parts);

/* GE of one part's components, uncalibrated (the table above). */
double spanfx_component_ge(const spanfx_part *part);

/* GE of one part: its components' figure times its unit's calibration factor. */
double spanfx_part_ge(const spanfx_part *part);

/* Whether a part kind is an array (multiplier, array divider, shifter): scaled by its unit's
 * first factor; every other kind by the second. */
int spanfx_part_is_array(int kind);

/* A unit's calibration factors {arrays, rest} (1 and 1 for a unit without RTL). */
void spanfx_unit_scale(int unit, double scale[2]);

/* Area by unit (SPANFX_UNIT_COUNT entries, GE) and in total. */
double spanfx_area(const spanfx_design *d, const spanfx_presence *p, double by_unit[SPANFX_UNIT_COUNT]);

/* Why unit u is left out for this stream and design, or NULL when it is present. */
const char *spanfx_unit_omitted(int unit, const spanfx_presence *p);

#endif
