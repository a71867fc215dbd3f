<!-- shref built-in scene "occlusion": analytic shapes on a ground plane with concavities:
     a sphere resting on the ground (contact shadow), an open upright cylinder (its inside is
     concave and seen from above), a rotated cube, and a back wall making a concave corner
     with the ground. White two-sided diffuse everywhere (the cylinder's inside faces away
     from its normals). Parameters: spp, width, height, fov, origin, target. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="width" value="160"/>
    <default name="height" value="120"/>
    <default name="fov" value="50"/>
    <default name="origin" value="0, 2.4, 4.2"/>
    <default name="target" value="0, -0.5, 0"/>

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

    <!-- ground: the unit rectangle (normal +Z) turned to face +Y, 8 x 8, at y = -1 -->
    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="4"/>
            <translate y="-1"/>
        </transform>
        <ref id="white"/>
    </shape>

    <!-- back wall facing +Z: a concave corner with the ground -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="4" y="1.5"/>
            <translate y="0.5" z="-1.8"/>
        </transform>
        <ref id="white"/>
    </shape>

    <shape type="sphere">
        <point name="center" value="-1.1, -0.45, 0.2"/>
        <float name="radius" value="0.55"/>
        <ref id="white"/>
    </shape>

    <!-- open tube standing on the ground -->
    <shape type="cylinder">
        <point name="p0" value="0.9, -1, -0.4"/>
        <point name="p1" value="0.9, 0, -0.4"/>
        <float name="radius" value="0.5"/>
        <ref id="white"/>
    </shape>

    <shape type="cube">
        <transform name="to_world">
            <scale value="0.3"/>
            <rotate y="1" angle="30"/>
            <translate x="0.1" y="-0.7" z="1.1"/>
        </transform>
        <ref id="white"/>
    </shape>
</scene>
