<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T11:39:22.602190+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="merge.nod.xml"/>
        <edge-files value="merge.edg.xml"/>
        <connection-files value="merge.con.xml"/>
    </input>

    <output>
        <output-file value="merge.net.xml"/>
    </output>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,60.00" convBoundary="0.00,0.00,3800.00,60.00" origBoundary="0.00,-60.00,3800.00,0.00" projParameter="!"/>

    <edge id=":merge_end_0" function="internal">
        <lane id=":merge_end_0_0" index="0" speed="33.33" length="8.00" shape="2796.00,55.20 2804.00,55.20"/>
        <lane id=":merge_end_0_1" index="1" speed="33.33" length="8.00" shape="2796.00,58.40 2804.00,58.40"/>
    </edge>
    <edge id=":merge_start_0" function="internal">
        <lane id=":merge_start_0_0" index="0" speed="27.77" length="3.31" shape="2466.53,51.67 2467.50,51.86 2468.16,51.96 2468.83,51.99 2469.82,52.00"/>
    </edge>
    <edge id=":merge_start_1" function="internal">
        <lane id=":merge_start_1_0" index="0" speed="33.33" length="3.32" shape="2466.50,55.20 2469.82,55.20"/>
        <lane id=":merge_start_1_1" index="1" speed="33.33" length="3.32" shape="2466.50,58.40 2469.82,58.40"/>
    </edge>

    <edge id="down" from="merge_end" to="end" priority="-1">
        <lane id="down_0" index="0" speed="33.33" length="996.00" shape="2804.00,55.20 3800.00,55.20"/>
        <lane id="down_1" index="1" speed="33.33" length="996.00" shape="2804.00,58.40 3800.00,58.40"/>
    </edge>
    <edge id="merge" from="merge_start" to="merge_end" priority="-1">
        <lane id="merge_0" index="0" speed="33.33" length="326.18" acceleration="1" shape="2469.82,52.00 2796.00,52.00"/>
        <lane id="merge_1" index="1" speed="33.33" length="326.18" shape="2469.82,55.20 2796.00,55.20"/>
        <lane id="merge_2" index="2" speed="33.33" length="326.18" shape="2469.82,58.40 2796.00,58.40"/>
    </edge>
    <edge id="ramp" from="ramp_start" to="merge_start" priority="-1">
        <lane id="ramp_0" index="0" speed="22.22" length="271.49" shape="2200.31,-1.57 2466.53,51.67"/>
    </edge>
    <edge id="up" from="start" to="merge_start" priority="-1">
        <lane id="up_0" index="0" speed="33.33" length="2466.50" shape="0.00,55.20 2466.50,55.20"/>
        <lane id="up_1" index="1" speed="33.33" length="2466.50" shape="0.00,58.40 2466.50,58.40"/>
    </edge>

    <junction id="end" type="dead_end" x="3800.00" y="60.00" incLanes="down_0 down_1" intLanes="" shape="3800.00,53.60 3800.00,60.00"/>
    <junction id="merge_end" type="priority" x="2800.00" y="60.00" incLanes="merge_0 merge_1 merge_2" intLanes=":merge_end_0_0 :merge_end_0_1" shape="2804.00,60.00 2804.00,53.60 2800.97,52.77 2799.03,51.23 2797.79,50.64 2796.00,50.40 2796.00,60.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="merge_start" type="priority" x="2500.00" y="60.00" incLanes="ramp_0 up_0 up_1" intLanes=":merge_start_0_0 :merge_start_1_0 :merge_start_1_1" shape="2469.82,60.00 2469.82,50.40 2468.71,50.39 2468.32,50.36 2467.94,50.31 2467.47,50.23 2466.85,50.11 2466.22,53.24 2466.50,53.60 2466.50,60.00">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="ramp_start" type="dead_end" x="2200.00" y="0.00" incLanes="" intLanes="" shape="2200.00,0.00 2200.63,-3.14"/>
    <junction id="start" type="dead_end" x="0.00" y="60.00" incLanes="" intLanes="" shape="0.00,60.00 0.00,53.60"/>

    <connection from="merge" to="down" fromLane="1" toLane="0" via=":merge_end_0_0" dir="s" state="M"/>
    <connection from="merge" to="down" fromLane="2" toLane="1" via=":merge_end_0_1" dir="s" state="M"/>
    <connection from="ramp" to="merge" fromLane="0" toLane="0" via=":merge_start_0_0" dir="s" state="M"/>
    <connection from="up" to="merge" fromLane="0" toLane="1" via=":merge_start_1_0" dir="s" state="M"/>
    <connection from="up" to="merge" fromLane="1" toLane="2" via=":merge_start_1_1" dir="s" state="M"/>

    <connection from=":merge_end_0" to="down" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":merge_end_0" to="down" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":merge_start_0" to="merge" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":merge_start_1" to="merge" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":merge_start_1" to="merge" fromLane="1" toLane="2" dir="s" state="M"/>

</net>
