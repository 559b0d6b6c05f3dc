// spanfx_span_dda: one channel of the span DDA (contract: rtl_model/spandda.h), LANES pixels per
// clock.
//
// A span is a start value c, a step g and a count n; its pixel k has the value c + k g modulo
// 2^w, the adder of a w-bit register (w = in_w, at most W: one instance of the widest register
// serves every channel, since the low w bits of a sum modulo 2^W are the sum modulo 2^w), given
// sign-extended from bit w - 1 as the register reads. Lane j of a beat holds pixel LANES b + j:
// the lanes start at c + j g (shift-and-add of the step) and all advance by LANES g.
//
// Stream: in_* (one span) -> out_* (ceil(n / LANES) beats; out_last on the span's last, out_lanes
// the lanes that hold pixels in it). A span is taken while the previous one's last beat leaves, so
// spans follow without a bubble; latency 1 (the first beat one clock after the span is taken),
// throughput LANES pixels per clock; the unit stalls while out_valid is high and out_ready low.
// Parameters (legal range): W 4..62, LANES 1, 2, 4, 8 or 16, CW 1..31 (count bits).
module spanfx_span_dda #(
    parameter W = 31,
    parameter LANES = 1,
    parameter CW = 16
) (
    input  wire                 clk,
    input  wire                 rst,
    input  wire                 in_valid,
    output wire                 in_ready,
    input  wire [W-1:0]         in_start,
    input  wire [W-1:0]         in_step,
    input  wire [CW-1:0]        in_count,
    input  wire [6:0]           in_w,
    output reg                  out_valid,
    input  wire                 out_ready,
    output wire [LANES*W-1:0]   out_value,
    output reg  [LANES-1:0]     out_lanes,
    output reg                  out_last
);
    reg [W-1:0]  acc;        // pixel 0 of the current beat, modulo 2^W
    reg [W-1:0]  step;
    reg [W-1:0]  stride;     // LANES g
    reg [CW-1:0] left;       // pixels after this beat
    reg [6:0]    w;

    wire en = ~out_valid | out_ready;
    // a new span enters when no beat is pending or the last one is leaving
    assign in_ready = en & (~out_valid | out_last);

    function [LANES-1:0] lanes_of;
        input [CW-1:0] n;
        integer j;
        begin
            for (j = 0; j < LANES; j = j + 1) lanes_of[j] = n > j;
        end
    endfunction

    // the register's w-bit value of a W-bit sum, sign-extended
    function [W-1:0] wrap_w;
        input [W-1:0] v;
        input [6:0] bits;
        reg [W-1:0] mask;
        begin
            mask = {W{1'b1}} >> (W - bits);
            wrap_w = (v & mask) | ({W{v[bits - 1]}} & ~mask);
        end
    endfunction

    genvar j;
    generate
        for (j = 0; j < LANES; j = j + 1) begin : lane
            assign out_value[j*W +: W] = wrap_w(acc + step * j, w);
        end
    endgenerate

    always @(posedge clk) begin
        if (rst) begin
            out_valid <= 1'b0;
        end else if (en) begin
            if (in_valid && in_ready && in_count != 0) begin
                acc       <= in_start;
                step      <= in_step;
                stride    <= in_step * LANES;
                w         <= in_w;
                out_valid <= 1'b1;
                out_lanes <= lanes_of(in_count);
                out_last  <= in_count <= LANES;
                left      <= in_count > LANES ? in_count - LANES : {CW{1'b0}};
            end else if (out_valid && !out_last) begin
                acc       <= acc + stride;
                out_lanes <= lanes_of(left);
                out_last  <= left <= LANES;
                left      <= left > LANES ? left - LANES : {CW{1'b0}};
            end else begin
                out_valid <= 1'b0;
            end
        end
    end
endmodule
