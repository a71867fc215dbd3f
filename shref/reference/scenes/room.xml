<!-- shref built-in scene "room": an open box (floor, ceiling, back and side walls, open
     towards the camera and the map), 4 wide, 2.5 high, 4 deep, with a sphere and a cube
     inside. Light enters through the open side only, so inside the box most light
     arrives after bouncing off the walls: the case where interreflection (the gi
     reference, prt-interreflected) matters. White two-sided diffuse (the GI reference
     uses the albedo of built-in scenes, 0.8 by default). Parameters: spp, width, height,
     fov, origin, target. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="width" value="160"/>
    <default name="height" value="120"/>
    <default name="fov" value="55"/>
    <default name="origin" value="0, 0.4, 5.2"/>
    <default name="target" value="0, -0.1, 0"/>

    <bsdf type="twosided" id="white">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="1"/>
        </bsdf>
    </bsdf>

    <sensor type="perspective">
        <float name="fov" value="$fov"/>
        <transform name="to_world">
            <lookat origin="$origin" target="$target" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$width"/>
            <integer name="height" value="$height"/>
            <string name="pixel_format" value="rgba"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <!-- the unit rectangle spans [-1, 1]^2 in its plane, normal +Z -->
    <shape type="rectangle">  <!-- floor, y = -1 -->
        <transform name="to_world">
            <scale x="2" y="2"/>
            <rotate x="1" angle="-90"/>
            <translate y="-1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">  <!-- ceiling, y = 1.5 -->
        <transform name="to_world">
            <scale x="2" y="2"/>
            <rotate x="1" angle="90"/>
            <translate y="1.5"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">  <!-- back wall, z = -2 -->
        <transform name="to_world">
            <scale x="2" y="1.25"/>
            <translate y="0.25" z="-2"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">  <!-- left wall, x = -2 -->
        <transform name="to_world">
            <scale x="2" y="1.25"/>
            <rotate y="1" angle="90"/>
            <translate x="-2" y="0.25"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">  <!-- right wall, x = 2 -->
        <transform name="to_world">
            <scale x="2" y="1.25"/>
            <rotate y="1" angle="-90"/>
            <translate x="2" y="0.25"/>
        </transform>
        <ref id="white"/>
    </shape>

    <shape type="sphere">
        <point name="center" value="-0.8, -0.45, -0.6"/>
        <float name="radius" value="0.55"/>
        <ref id="white"/>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.4"/>
            <rotate y="1" angle="25"/>
            <translate x="0.8" y="-0.6" z="-0.2"/>
        </transform>
        <ref id="white"/>
    </shape>
</scene>
