<!-- shref built-in scene "sphere": one analytic sphere (convex: nothing occludes anything,
     so shadowed = unshadowed and SH truncation error is isolated). White diffuse.
     Parameters: spp, width, height, fov, origin, target (mi.load_file keyword arguments). -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="width" value="128"/>
    <default name="height" value="128"/>
    <default name="fov" value="34"/>
    <default name="origin" value="0, 2, 3.4641"/>
    <default name="target" value="0, 0, 0"/>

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

    <shape type="sphere">
        <point name="center" value="0, 0, 0"/>
        <float name="radius" value="1"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="1"/>
        </bsdf>
    </shape>
</scene>
