<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T12:02:58.769020+00:00 by Eclipse SUMO netconvert 1.28.0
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

    <location netOffset="0.00,60.00" convBoundary="0.00,0.00,3126.00,60.00" origBoundary="0.00,-60.00,3126.00,0.00" projParameter="!"/>

    <edge id=":merge_end_0" function="internal">
        <lane id=":merge_end_0_0" index="0" speed="33.33" length="8.00" shape="2322.00,55.20 2330.00,55.20"/>
        <lane id=":merge_end_0_1" index="1" speed="33.33" length="8.00" shape="2322.00,58.40 2330.00,58.40"/>
    </edge>
    <edge id=":merge_start_0" function="internal">
        <lane id=":merge_start_0_0" index="0" speed="27.77" length="3.31" shape="1966.53,51.67 1967.50,51.86 1968.16,51.96 1968.83,51.99 1969.82,52.00"/>
    </edge>
    <edge id=":merge_start_1" function="internal">
        <lane id=":merge_start_1_0" index="0" speed="33.33" length="3.32" shape="1966.50,55.20 1969.82,55.20"/>
        <lane id=":merge_start_1_1" index="1" speed="33.33" length="3.32" shape="1966.50,58.40 1969.82,58.40"/>
    </edge>
    <edge id=":narrow_0" function="internal">
        <lane id=":narrow_0_0" index="0" speed="33.33" length="0.10" shape="1000.00,55.20 1000.00,55.20"/>
        <lane id=":narrow_0_1" index="1" speed="33.33" length="0.10" shape="1000.00,58.40 1000.00,58.40"/>
    </edge>

    <edge id="down" from="merge_end" to="end" priority="-1">
        <lane id="down_0" index="0" speed="33.33" length="796.00" shape="2330.00,55.20 3126.00,55.20"/>
        <lane id="down_1" index="1" speed="33.33" length="796.00" shape="2330.00,58.40 3126.00,58.40"/>
    </edge>
    <edge id="entry" from="start" to="narrow" priority="-1">
        <lane id="entry_0" index="0" speed="33.33" length="1000.00" shape="0.00,55.20 1000.00,55.20"/>
        <lane id="entry_1" index="1" speed="33.33" length="1000.00" shape="0.00,58.40 1000.00,58.40"/>
    </edge>
    <edge id="merge" from="merge_start" to="merge_end" priority="-1">
        <lane id="merge_0" index="0" speed="33.33" length="352.18" acceleration="1" shape="1969.82,52.00 2322.00,52.00"/>
        <lane id="merge_1" index="1" speed="33.33" length="352.18" shape="1969.82,55.20 2322.00,55.20"/>
        <lane id="merge_2" index="2" speed="33.33" length="352.18" shape="1969.82,58.40 2322.00,58.40"/>
    </edge>
    <edge id="ramp" from="ramp_start" to="merge_start" priority="-1">
        <lane id="ramp_0" index="0" speed="22.22" length="271.49" shape="1700.31,-1.57 1966.53,51.67"/>
    </edge>
    <edge id="up" from="narrow" to="merge_start" priority="-1">
        <lane id="up_0" index="0" speed="33.33" length="966.50" shape="1000.00,55.20 1966.50,55.20"/>
        <lane id="up_1" index="1" speed="33.33" length="966.50" shape="1000.00,58.40 1966.50,58.40"/>
    </edge>

    <junction id="end" type="dead_end" x="3126.00" y="60.00" incLanes="down_0 down_1" intLanes="" shape="3126.00,53.60 3126.00,60.00"/>
    <junction id="merge_end" type="priority" x="2326.00" y="60.00" incLanes="merge_0 merge_1 merge_2" intLanes=":merge_end_0_0 :merge_end_0_1" shape="2330.00,60.00 2330.00,53.60 2326.97,52.77 2325.03,51.23 2323.79,50.64 2322.00,50.40 2322.00,60.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="merge_start" type="priority" x="2000.00" y="60.00" incLanes="ramp_0 up_0 up_1" intLanes=":merge_start_0_0 :merge_start_1_0 :merge_start_1_1" shape="1969.82,60.00 1969.82,50.40 1968.71,50.39 1968.32,50.36 1967.94,50.31 1967.47,50.23 1966.85,50.11 1966.22,53.24 1966.50,53.60 1966.50,60.00">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="narrow" type="priority" x="1000.00" y="60.00" incLanes="entry_0 entry_1" intLanes=":narrow_0_0 :narrow_0_1" shape="1000.00,60.00 1000.00,53.60 1000.00,60.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="ramp_start" type="dead_end" x="1700.00" y="0.00" incLanes="" intLanes="" shape="1700.00,-0.00 1700.63,-3.14"/>
    <junction id="start" type="dead_end" x="0.00" y="60.00" incLanes="" intLanes="" shape="0.00,60.00 0.00,53.60"/>

    <connection from="entry" to="up" fromLane="0" toLane="0" via=":narrow_0_0" dir="s" state="M"/>
    <connection from="entry" to="up" fromLane="1" toLane="1" via=":narrow_0_1" dir="s" state="M"/>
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
    <connection from=":narrow_0" to="up" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":narrow_0" to="up" fromLane="1" toLane="1" dir="s" state="M"/>

</net>
