<?xml version="1.0" encoding="UTF-8"?>
<!-- Demand above the merge's capacity: 8000 veh/h on the two mainline lanes and 1500 veh/h on
     the ramp for the whole run, so a queue forms upstream of the merge and the detectors
     downstream measure its discharge. Vehicles take their vType from the "traffic"
     distribution (merge.mix.rou.xml). -->
<routes>
    <route id="mainline" edges="up merge down"/>
    <route id="onramp" edges="ramp merge down"/>
    <flow id="main" type="traffic" route="mainline" begin="0" end="86400" vehsPerHour="8000"
          departLane="free" departSpeed="max"/>
    <flow id="ramp" type="traffic" route="onramp" begin="0" end="86400" vehsPerHour="1500"
          departLane="free" departSpeed="max"/>
</routes>
