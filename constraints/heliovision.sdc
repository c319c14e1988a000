# Clocks of the heliovision sensor for the open flow (make pnr: nextpnr-ecp5 --sdc).
# tb/pnr.py passes each core only the create_clock lines of the ports it has:
# every core has clk; the integrated sensor has clk and cam_clk.

# System clock: 100 MHz, the clock every figure of the design assumes (the paper's Helios board).
create_clock -period 10.0 -name clk [get_ports clk]

# Camera pixel clock: asynchronous to clk (docs/camera.md; the ingress crosses it in an AsyncFIFO).
# The paper does not give its frequency; 100 MHz is an upper bound for a VGA camera at 30-60 fps, so a
# design that meets it meets any real pixel clock. Edit it for your camera.
create_clock -period 10.0 -name cam_clk [get_ports cam_clk]

# clk and cam_clk are unrelated: nextpnr reports the paths between them but checks no constraint there;
# the vendor flow bounds those crossings instead (constraints/heliovision.ucf).
