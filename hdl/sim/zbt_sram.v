// Behavioural model of the Helios board's external SRAM, for simulation only (docs/sram.md).
//
// A synchronous, pipelined (ZBT-style) SRAM of 2**ADDR_BITS 32-bit words with byte enables: one read
// or one write is accepted on every rising edge where `req` is high, with no turnaround cycles.
// Write data and byte enables accompany the address. Read data of a request accepted at edge k is
// on `rdata` between edges k + latency - 1 and k + latency, for the reader to capture at edge
// k + latency, with `rvalid` high meanwhile (a real device has no rvalid; the model provides it
// so that testbenches can check the controller's timing).
// `latency` (1..MAX_LATENCY) may change only while no read is in flight.
module zbt_sram #(
    parameter ADDR_BITS = 20,
    parameter MAX_LATENCY = 4
) (
    input  wire                 clk,
    input  wire [2:0]           latency,
    input  wire                 req,
    input  wire                 we,
    input  wire [ADDR_BITS-1:0] addr,
    input  wire [3:0]           be,
    input  wire [31:0]          wdata,
    output wire [31:0]          rdata,
    output wire                 rvalid
);
    reg [31:0] mem [0:(1 << ADDR_BITS) - 1];
    reg [31:0] data_pipe [1:MAX_LATENCY];
    reg [MAX_LATENCY:1] valid_pipe;
    integer i;

    initial begin
        // Zero contents keep 4-state simulators from returning X for never-written words.
        for (i = 0; i < (1 << ADDR_BITS); i = i + 1)
            mem[i] = 32'h0;
        valid_pipe = 0;
        for (i = 1; i <= MAX_LATENCY; i = i + 1)
            data_pipe[i] = 32'h0;
    end

    always @(posedge clk) begin
        if (req && we) begin
            if (be[0]) mem[addr][7:0]   <= wdata[7:0];
            if (be[1]) mem[addr][15:8]  <= wdata[15:8];
            if (be[2]) mem[addr][23:16] <= wdata[23:16];
            if (be[3]) mem[addr][31:24] <= wdata[31:24];
        end
        data_pipe[1] <= mem[addr];
        valid_pipe[1] <= req && !we;
        for (i = 2; i <= MAX_LATENCY; i = i + 1) begin
            data_pipe[i] <= data_pipe[i - 1];
            valid_pipe[i] <= valid_pipe[i - 1];
        end
    end

    assign rdata = data_pipe[latency];
    assign rvalid = valid_pipe[latency];
endmodule
