<?xml version="1.0" encoding="UTF-8"?>
<!-- Demand above the merge's capacity for every traffic mix: 20000 veh/h on the mainline,
     inserted anywhere along the 1 km two-lane "entry" edge (departPos="random_free": wherever a
     safe gap is free, on the lane with most room, at the fastest safe speed) rather than at
     its start only, where SUMO inserts no faster than the inserted vehicle's own safe gap
     allows; and 1500 veh/h on the ramp, for the whole run. A queue forms on an approach of the
     merge and the detectors downstream measure its discharge. Vehicles take their vType from the "traffic"
     distribution (merge.mix.rou.xml). -->
<routes>
    <route id="mainline" edges="entry up merge down"/>
    <route id="onramp" edges="ramp merge down"/>
    <flow id="main" type="traffic" route="mainline" begin="0" end="86400" vehsPerHour="20000"
          departLane="free" departSpeed="max" departPos="random_free"/>
    <flow id="ramp" type="traffic" route="onramp" begin="0" end="86400" vehsPerHour="1500"
          departLane="free" departSpeed="max"/>
</routes>
