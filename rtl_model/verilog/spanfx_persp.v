// spanfx_persp: the perspective divider, exact method (contract: rtl_model/persp.h), a = A / Q
// for the span DDA's A (an attribute times q) and Q (q = 1/w), both W-bit two's complement
// registers sQ(DI).(F), W = 1 + DI + F:
//
//   a = round_half_even(|A| 2^F / Q) with A's sign, clamped to the register's range;
//   Q <= 0 gives 0 (no quotient is defined; the C model counts it), and so does A = 0.
//
// A quotient of 2^DI or more lies outside the register: it is found before the rows, by one
// comparison (|A| >= Q 2^DI), and saturates. Otherwise the quotient has DI + F bits of value
// and a guard bit: DI + F + 1 rows of a restoring divider, each a compare and subtract and a
// register, starting from the remainder |A| / 2^DI (below Q) and bringing down |A|'s low DI bits
// and then F + 1 zeros; the last row's guard bit, the sticky remainder and the quotient's parity
// round to nearest even, and the result clamps to 2^(W-1) - 1 (or 2^(W-1) when negative).
//
// Stream: in_valid/in_ready, out_valid/out_ready; one division per clock, latency DI + F + 2
// (the rows, then the rounding into the output register); the whole pipeline stalls while
// out_valid is high and out_ready low. Registered outputs.
// Parameters (legal range): DI 1..8, F 4..32.
module spanfx_persp #(
    parameter DI = 6,
    parameter F = 24
) (
    input  wire         clk,
    input  wire         rst,
    input  wire         in_valid,
    output wire         in_ready,
    input  wire [W-1:0] in_aq,
    input  wire [W-1:0] in_q,
    output reg          out_valid,
    input  wire         out_ready,
    output reg  [W-1:0] out_a
);
    localparam W = 1 + DI + F;
    localparam R = DI + F + 1;          // rows: the value's bits and a guard bit

    wire en = ~out_valid | out_ready;
    assign in_ready = en;

    // the operands: |A| (up to 2^(W-1)), Q, and what decides the result before the rows
    wire          neg = in_aq[W-1];
    wire [W-1:0]  mag = neg ? (~in_aq + 1'b1) : in_aq;
    wire          q_bad = in_q[W-1] | (in_q == {W{1'b0}});
    wire [W+DI:0] q_big = {{(DI + 1){1'b0}}, in_q} << DI;
    wire          over = ~q_bad & ({{(DI + 1){1'b0}}, mag} >= q_big);
    wire          zero = q_bad | (mag == {W{1'b0}});

    // the rows' registers (1 .. R): remainder (below Q, W bits), Q, quotient so far, |A|'s bits
    // still to bring down, and the flags and sign carried along
    reg [W-1:0] rem [0:R];
    reg [W-1:0] qd  [0:R];
    reg [R-1:0] quo [0:R];
    reg [DI-1:0] low [0:R];
    reg          vld [0:R];
    reg          sgn [0:R], ovf [0:R], zro [0:R];

    genvar k;
    generate
        for (k = 0; k < R; k = k + 1) begin : g_row
            // row 0 takes the operands (the remainder |A| / 2^DI, |A|'s low DI bits to come),
            // the others the registers of the row before
            wire [W-1:0]  r_in = k == 0 ? mag >> DI : rem[k];
            wire [W-1:0]  q_in = k == 0 ? in_q : qd[k];
            wire [R-1:0]  p_in = k == 0 ? {R{1'b0}} : quo[k];
            wire [DI-1:0] l_in = k == 0 ? mag[DI-1:0] : low[k];
            wire          v_in = k == 0 ? in_valid : vld[k];
            wire          s_in = k == 0 ? neg : sgn[k];
            wire          o_in = k == 0 ? over : ovf[k];
            wire          z_in = k == 0 ? zero : zro[k];
            // the bit brought down: |A|'s next low bit, then zeros (the fraction and the guard)
            wire          bit_in = k < DI ? l_in[DI-1] : 1'b0;
            wire [W:0]    r2 = {r_in, bit_in};
            wire          ge = r2 >= {1'b0, q_in};
            wire [W:0]    rn = ge ? r2 - {1'b0, q_in} : r2;
            always @(posedge clk) begin
                if (rst) begin
                    vld[k + 1] <= 1'b0;
                end else if (en) begin
                    vld[k + 1] <= v_in;
                    rem[k + 1] <= rn[W-1:0];
                    qd[k + 1]  <= q_in;
                    quo[k + 1] <= {p_in[R-2:0], ge};
                    low[k + 1] <= l_in << 1;
                    sgn[k + 1] <= s_in;
                    ovf[k + 1] <= o_in;
                    zro[k + 1] <= z_in;
                end
            end
        end
    endgenerate

    // rounding to nearest even on the magnitude, then the register's clamp and the sign
    wire          guard = quo[R][0];
    wire [R-1:0]  qh = {1'b0, quo[R][R-1:1]};
    wire          sticky = rem[R] != {W{1'b0}};
    wire [R:0]    qr = {1'b0, qh} + {{R{1'b0}}, guard & (sticky | qh[0])};
    wire [R:0]    lim = ({{R{1'b0}}, 1'b1} << (W - 1)) - {{R{1'b0}}, ~sgn[R]};
    wire [R:0]    mg = ovf[R] || qr > lim ? lim : qr;
    wire [W-1:0]  mw = mg[W-1:0];

    always @(posedge clk) begin
        if (rst) begin
            out_valid <= 1'b0;
        end else if (en) begin
            out_valid <= vld[R];
            out_a <= zro[R] ? {W{1'b0}} : sgn[R] ? (~mw + 1'b1) : mw;
        end
    end
endmodule
