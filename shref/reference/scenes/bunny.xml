<!-- shref built-in scene "bunny": the Stanford bunny (a real scanned mesh: Stanford 3D
     Scanning Repository, Stanford University Computer Graphics Laboratory; G. Turk and
     M. Levoy 1994; low-resolution reconstruction from the npm package "bunny" 1.0.1,
     "Public Domain"; converted by tools/make_bunny_mesh.py) standing on a ground plane:
     self-occlusion (ears, neck, legs), contact shadow, smooth interpolated normals over a
     coarse scan (1839 vertices). White two-sided diffuse. Parameters: spp, width, height,
     fov, origin, target. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="width" value="160"/>
    <default name="height" value="120"/>
    <default name="fov" value="38"/>
    <default name="origin" value="1.6, 1.2, 3.4"/>
    <default name="target" value="0, -0.3, 0"/>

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

    <shape type="ply">
        <string name="filename" value="meshes/bunny.ply"/>
        <ref id="white"/>
    </shape>

    <!-- ground: 6 x 6 at y = -1 (the bunny rests on it) -->
    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="3"/>
            <translate y="-1"/>
        </transform>
        <ref id="white"/>
    </shape>
</scene>
