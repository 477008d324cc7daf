<?xml version="1.0" encoding="UTF-8"?>
<!-- Demand above the merge's capacity for every traffic mix: 10000 veh/h inserted on the four
     lanes of "entry" (each vehicle on the lane with most free space, at the fastest safe speed)
     and 1500 veh/h on the ramp for the whole run, so a queue forms upstream of the merge and the
     detectors downstream measure its discharge. Vehicles take their vType from the "traffic"
     distribution (merge.mix.rou.xml). -->
<routes>
    <route id="mainline" edges="entry up merge down"/>
    <route id="onramp" edges="ramp merge down"/>
    <flow id="main" type="traffic" route="mainline" begin="0" end="86400" vehsPerHour="16000"
          departLane="free" departSpeed="max" departPos="random_free"/>
    <flow id="ramp" type="traffic" route="onramp" begin="0" end="86400" vehsPerHour="1500"
          departLane="free" departSpeed="max"/>
</routes>
