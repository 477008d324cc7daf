<?xml version="1.0" encoding="UTF-8"?>
<!-- Entry lanes straight on; ramp onto the acceleration lane, mainline lanes straight through;
     the acceleration lane ends (vehicles on it must change left before merge_end). -->
<connections>
    <connection from="entry" to="up" fromLane="0" toLane="0"/>
    <connection from="entry" to="up" fromLane="1" toLane="1"/>
    <connection from="ramp" to="merge" fromLane="0" toLane="0"/>
    <connection from="up" to="merge" fromLane="0" toLane="1"/>
    <connection from="up" to="merge" fromLane="1" toLane="2"/>
    <connection from="merge" to="down" fromLane="1" toLane="0"/>
    <connection from="merge" to="down" fromLane="2" toLane="1"/>
</connections>
