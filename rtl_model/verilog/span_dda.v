// span_dda: one channel of the span DDA, the RTL counterpart of spanfx_span_run()
// (rtl_model/spandda.c). Verilog-2001, synthesizable.
//
// The accumulator wraps modulo 2^W on purpose: the C model's registers wrap the same way, and the
// golden vectors record the wrapped values, so any saturation or overflow trap here would break
// bit-exactness. Because the low w bits of a sum modulo 2^W equal the sum modulo 2^w for any
// w <= W, one instance of the widest register serves every narrower channel: a user compares only
// the channel's own w low bits.
module span_dda #(
    parameter W = 40
) (
    input  wire         clk,
    input  wire         rst,         // synchronous, active high: timed like any other data input
    input  wire         load,
    input  wire         step,
    input  wire [W-1:0] start,
    input  wire [W-1:0] step_value,
    output wire [W-1:0] value
);

    reg [W-1:0] acc;

    // Load wins over step so that a new span can start on the cycle after the previous span's
    // last pixel without a bubble, whatever the sequencer leaves on step.
    always @(posedge clk) begin
        if (rst)
            acc <= {W{1'b0}};
        else if (load)
            acc <= start;
        else if (step)
            acc <= acc + step_value;  // no carry out: wrap-around is the model's arithmetic
    end

    assign value = acc;

endmodule
